#include "scene/gltf_uri_sandbox.h"

#include <fstream>

namespace pbgi::gltf {
namespace {

namespace fs = std::filesystem;

int hex_value(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

// Empty when `uri` is a plain relative path that stays below its folder.
std::string uri_problem(const std::string& uri) {
    if (uri.empty()) return "empty URI";
    if (uri.find('\0') != std::string::npos) return "contains a NUL byte";
    if (uri[0] == '/') return "absolute paths are refused";
    if (uri.find('\\') != std::string::npos) return "backslashes are refused";
    // RFC 3986: a relative reference has no ':' in its first segment; one there is a scheme
    // (file:, http:) or a drive letter.
    if (uri.substr(0, uri.find('/')).find(':') != std::string::npos)
        return "URI schemes and drive letters are refused";
    size_t start = 0;
    while (start <= uri.size()) {
        size_t end = uri.find('/', start);
        if (end == std::string::npos) end = uri.size();
        if (uri.compare(start, end - start, "..") == 0) return "`..` components are refused";
        start = end + 1;
    }
    return "";
}

}  // namespace

std::string percent_decode(const std::string& s) {
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() && hex_value(s[i + 1]) >= 0 &&
            hex_value(s[i + 2]) >= 0) {
            out += char(hex_value(s[i + 1]) * 16 + hex_value(s[i + 2]));
            i += 2;
        } else {
            out += s[i];
        }
    }
    return out;
}

namespace {

std::string refusal_reason(const std::string& uri) {
    std::string why = uri_problem(uri);
    if (!why.empty()) return why;
    // tinygltf already percent-decoded once; a second level must not smuggle `..` through.
    std::string decoded = percent_decode(uri);
    if (decoded != uri) {
        why = uri_problem(decoded);
        if (!why.empty()) return why + " (after percent-decoding)";
    }
    return "";
}

bool inside(const fs::path& root, const fs::path& p) {
    auto r = root.begin(), q = p.begin();
    for (; r != root.end(); ++r, ++q) {
        if (q == p.end() || *q != *r) return false;
    }
    return true;
}

bool allowed_path(const FileAccess& files, const std::string& path) {
    return files.allow_external && !path.empty() && files.uri_of_path.count(path) > 0;
}

}  // namespace

std::string expand_file_path(const std::string& joined, void* user) {
    auto* files = static_cast<FileAccess*>(user);
    std::string uri = joined;
    // base_dir is empty, so tinygltf asks for the URI as is and then for "./" + URI; both must
    // mean the scene folder, never the working directory.
    if (uri.rfind("./", 0) == 0) uri.erase(0, 2);
    auto refuse = [&](const std::string& why) {
        files->refused.push_back({uri, why});
        return std::string();
    };
    if (!files->allow_external)
        return refuse(
            "external files are refused when loading from memory (only data URIs and the GLB "
            "binary chunk)");
    std::string why = refusal_reason(uri);
    if (!why.empty()) return refuse(why);
    std::error_code ec;
    fs::path p = fs::weakly_canonical(files->root / uri, ec);
    if (ec) return refuse("cannot resolve the path");
    // Canonicalising resolves symlinks, so a link inside the folder cannot lead out of it.
    if (!inside(files->root, p)) return refuse("resolves outside the scene folder");
    files->uri_of_path[p.string()] = uri;
    return p.string();
}

bool file_exists(const std::string& path, void* user) {
    auto* files = static_cast<FileAccess*>(user);
    std::error_code ec;
    return allowed_path(*files, path) && fs::is_regular_file(path, ec);
}

bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                     void* user) {
    auto* files = static_cast<FileAccess*>(user);
    auto fail = [&](const std::string& why) {
        if (allowed_path(*files, path)) files->refused.push_back({files->uri_of_path[path], why});
        if (err) *err += why;
        return false;
    };
    std::error_code ec;
    if (!allowed_path(*files, path) || !fs::is_regular_file(path, ec))
        return fail("not a file inside the scene folder");
    uint64_t size = fs::file_size(path, ec);
    if (ec) return fail("cannot read the file size");
    if (size > files->budget)
        return fail("file of " + std::to_string(size) + " bytes is over the remaining limit of " +
                    std::to_string(files->budget) + " bytes");
    std::ifstream in(path, std::ios::binary);
    out->resize(size_t(size));
    if (size > 0 && !in.read(reinterpret_cast<char*>(out->data()), std::streamsize(size)))
        return fail("read failed");
    files->budget -= size;
    return true;
}

bool write_whole_file(std::string* err, const std::string&, const std::vector<unsigned char>&,
                      void*) {
    if (err) *err += "writing is not allowed";
    return false;
}

}  // namespace pbgi::gltf
