#include "util.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <random>
#include <stdexcept>

#include "util/error.h"

namespace pbgi::server {

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
    if (!ctx_ || EVP_DigestInit_ex(static_cast<EVP_MD_CTX*>(ctx_), EVP_sha256(), nullptr) != 1) {
        EVP_MD_CTX_free(static_cast<EVP_MD_CTX*>(ctx_));
        throw std::runtime_error("SHA-256 init failed");
    }
}

Sha256::~Sha256() { EVP_MD_CTX_free(static_cast<EVP_MD_CTX*>(ctx_)); }

void Sha256::update(const void* data, size_t n) {
    if (EVP_DigestUpdate(static_cast<EVP_MD_CTX*>(ctx_), data, n) != 1)
        throw std::runtime_error("SHA-256 failed");
}

std::string Sha256::hex() {
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    if (EVP_DigestFinal_ex(static_cast<EVP_MD_CTX*>(ctx_), digest, &len) != 1)
        throw std::runtime_error("SHA-256 failed");
    static const char* hex = "0123456789abcdef";
    std::string out(size_t(len) * 2, '0');
    for (unsigned i = 0; i < len; ++i) {
        out[2 * i] = hex[digest[i] >> 4];
        out[2 * i + 1] = hex[digest[i] & 15];
    }
    return out;
}

std::string sha256_hex(const void* data, size_t n) {
    Sha256 sha;
    sha.update(data, n);
    return sha.hex();
}

uint64_t fnv1a64(const void* data, size_t n, uint64_t h) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

std::string random_hex(size_t bytes) {
    static const char* hex = "0123456789abcdef";
    std::random_device rd;  // /dev/urandom on Linux
    std::string out;
    out.reserve(bytes * 2);
    for (size_t i = 0; i < bytes; ++i) {
        unsigned v = rd() & 0xff;
        out += hex[v >> 4];
        out += hex[v & 15];
    }
    return out;
}

bool is_hex_id(std::string_view s, size_t len) {
    if (s.size() != len) return false;
    for (char c : s)
        if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
    return true;
}

int64_t now_ms() {
    using namespace std::chrono;
    return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

std::string iso_time(int64_t ms) {
    if (ms <= 0) return "";
    std::time_t t = std::time_t(ms / 1000);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[40];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
    char out[48];
    std::snprintf(out, sizeof out, "%s.%03dZ", buf, int(ms % 1000));
    return out;
}

namespace {

void fsync_dir(const std::string& dir) {
    int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        ::fsync(fd);
        ::close(fd);
    }
}

}  // namespace

namespace {

// A full disk is the client's to know about (retry later, 503 insufficient_storage); any other
// write failure is ours (output_failed, 500). Either way the error names the file, not the path.
[[noreturn]] void throw_write_error(const std::string& path, const char* what, int e) {
    namespace fs = std::filesystem;
    const fs::path p(path);
    const std::string name = (p.parent_path().filename() / p.filename()).string();
    if (e == ENOSPC || e == EDQUOT)
        throw pbgi::Error("insufficient_storage", name,
                          std::string("the data folder is full (") + what +
                              " failed: " + std::strerror(e) + "); nothing was written");
    throw OutputError(name, std::string(what) + " failed: " + std::strerror(e));
}

}  // namespace

void write_file_atomic(const std::string& path, const void* data, size_t n) {
    namespace fs = std::filesystem;
    const std::string dir = fs::path(path).parent_path().string();
    const std::string tmp = path + ".tmp." + random_hex(6);
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0640);
    if (fd < 0) throw_write_error(path, "create", errno);
    // Every failure below removes the temporary, so a full disk never leaves part of a file.
    auto fail = [&](const char* what, int e) {
        if (fd >= 0) ::close(fd);
        ::unlink(tmp.c_str());
        throw_write_error(path, what, e);
    };
    const auto* p = static_cast<const char*>(data);
    size_t left = n;
    while (left > 0) {
        ssize_t w = ::write(fd, p, left);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) fail("write", w < 0 ? errno : ENOSPC);
        p += w;
        left -= size_t(w);
    }
    if (::fsync(fd) != 0) fail("fsync", errno);
    const int closed = ::close(fd);
    fd = -1;
    if (closed != 0) fail("close", errno);
    if (::rename(tmp.c_str(), path.c_str()) != 0) fail("rename", errno);
    fsync_dir(dir.empty() ? "." : dir);
}

std::vector<uint8_t> read_file(const std::string& path) {
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) throw OutputError(path, std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        throw OutputError(path, "not a regular file");
    }
    std::vector<uint8_t> out(size_t(st.st_size));
    size_t got = 0;
    while (got < out.size()) {
        ssize_t r = ::read(fd, out.data() + got, out.size() - got);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) break;
        got += size_t(r);
    }
    ::close(fd);
    if (got != out.size()) throw OutputError(path, "short read");
    return out;
}

int json_depth(std::string_view text, int limit) {
    int depth = 0, max_depth = 0;
    bool in_string = false, escape = false;
    for (char c : text) {
        if (in_string) {
            if (escape)
                escape = false;
            else if (c == '\\')
                escape = true;
            else if (c == '"')
                in_string = false;
            continue;
        }
        if (c == '"')
            in_string = true;
        else if (c == '[' || c == '{') {
            if (++depth > max_depth) max_depth = depth;
            if (max_depth > limit) return max_depth;
        } else if (c == ']' || c == '}') {
            --depth;
        }
    }
    return max_depth;
}

std::string dump_json(const Json& j, int indent) {
    return j.dump(indent, ' ', false, Json::error_handler_t::replace);
}

uint64_t parse_bytes(const std::string& text) {
    if (text.empty()) throw std::invalid_argument("empty size");
    // stoull reads "-1" (and " -1") as 2^64-1: only digits may start a size.
    if (text[0] < '0' || text[0] > '9') throw std::invalid_argument("not a non-negative size");
    size_t pos = 0;
    unsigned long long v = std::stoull(text, &pos);
    std::string suffix = text.substr(pos);
    for (char& c : suffix) c = char(std::toupper(static_cast<unsigned char>(c)));
    if (!suffix.empty() && suffix.back() == 'B') suffix.pop_back();
    if (!suffix.empty() && suffix.back() == 'I') suffix.pop_back();
    int shift = 0;
    if (suffix.empty())
        shift = 0;
    else if (suffix == "K")
        shift = 10;
    else if (suffix == "M")
        shift = 20;
    else if (suffix == "G")
        shift = 30;
    else if (suffix == "T")
        shift = 40;
    else
        throw std::invalid_argument("unknown size suffix '" + text.substr(pos) + "'");
    if (shift > 0 && v > (~0ull >> shift)) throw std::invalid_argument("size too large");
    return uint64_t(v) << shift;
}

double parse_count(const std::string& text) {
    if (text.empty() || text[0] < '0' || text[0] > '9')
        throw std::invalid_argument("not a non-negative count");
    size_t pos = 0;
    double v = std::stod(text, &pos);
    const std::string suffix = text.substr(pos);
    static const std::pair<const char*, double> units[] = {
        {"", 1.0}, {"K", 1e3}, {"M", 1e6}, {"G", 1e9}, {"T", 1e12}};
    for (const auto& [name, scale] : units)
        if (suffix == name) {
            v *= scale;
            if (!std::isfinite(v)) throw std::invalid_argument("count too large");
            return v;
        }
    throw std::invalid_argument("unknown count suffix '" + suffix + "'");
}

}  // namespace pbgi::server
