// libFuzzer target: pbgi::load_gltf_memory, GLB and JSON glTF, with our validation on top.
// tinygltf's implementation is compiled into this translation unit (not Debian's .so) so ASan and
// UBSan see inside it. No TINYGLTF_NO_* macros: gltf_loader.cpp is compiled without them, and
// they would change the TinyGLTF class layout. stb_image comes from libstb (-lstb).
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "scene/gltf_loader.h"
#include "util/error.h"

// PBGI_FUZZ_VERBOSE=1 prints each load's outcome (to check that seeds load).
static const bool verbose = std::getenv("PBGI_FUZZ_VERBOSE") != nullptr;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    pbgi::LoadLimits limits;
    // Keep one input's work bounded so the fuzzer measures bugs, not big allocations.
    limits.max_file_bytes = 1 << 20;
    limits.max_triangles = 1 << 16;
    limits.max_texture_pixels = 1 << 16;
    try {
        pbgi::Scene scene = pbgi::load_gltf_memory(data, size, limits);
        if (verbose) std::fprintf(stderr, "loaded\n");
    } catch (const pbgi::Error& e) {
        // InvalidScene / LimitExceeded: the expected answer to a bad file.
        if (verbose) std::fprintf(stderr, "invalid: %s\n", e.what());
    }
    return 0;
}
