// libFuzzer target: the point-cloud cache-file decoder, server::decode_cloud.
// Each input is decoded twice: as given (header, size and checksum checks), and with the payload
// size and FNV-1a checksum patched to match, so mutations reach the payload parser and the octree
// rebuild instead of dying at the checksum. The expected key is the file's own key.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "cloud_file.h"
#include "util.h"
#include "util/error.h"

namespace {

constexpr size_t kHeaderBytes = 32;
// PBGI_FUZZ_VERBOSE=1 prints each decode's outcome (to check that seeds decode).
const bool verbose = std::getenv("PBGI_FUZZ_VERBOSE") != nullptr;

std::string key_of(const uint8_t* data, size_t size) {
    if (size < kHeaderBytes + 4) return "";
    uint32_t n;
    std::memcpy(&n, data + kHeaderBytes, 4);
    if (n > size - kHeaderBytes - 4) return "";
    return std::string(reinterpret_cast<const char*>(data + kHeaderBytes + 4), n);
}

void decode(const uint8_t* data, size_t size, const std::string& key) {
    try {
        auto baked = pbgi::server::decode_cloud(data, size, key);
        if (verbose) std::fprintf(stderr, "decoded %zu surfels\n", baked->cloud.size());
    } catch (const pbgi::server::CorruptCloudFile& e) {
        if (verbose) std::fprintf(stderr, "corrupt: %s\n", e.what());
    } catch (const pbgi::Error& e) {
        if (verbose) std::fprintf(stderr, "error: %s\n", e.what());
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string key = key_of(data, size);
    decode(data, size, key);
    if (size < kHeaderBytes) return 0;
    std::vector<uint8_t> fixed(data, data + size);
    const uint64_t payload = size - kHeaderBytes;
    const uint64_t sum = pbgi::server::fnv1a64(fixed.data() + kHeaderBytes, payload);
    std::memcpy(fixed.data() + 16, &payload, 8);
    std::memcpy(fixed.data() + 24, &sum, 8);
    decode(fixed.data(), fixed.size(), key);
    return 0;
}
