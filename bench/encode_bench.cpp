// Encode cost of a render-like image with pbgi's AOVs (beauty + direct, indirect, albedo, normal,
// depth: 16 channels): process CPU time (all threads, so a threaded encoder is not flattered) of
// encode_image for float EXR, half EXR and PNG, medians, printed as JSON.
// Usage: pbgi_encode_bench [size (1024)] [repeats (5)] [folder: also write the three files there,
// with a few NaN/Inf/huge/tiny values, to compare two builds' pixels; "-" for none]
// [threads (0: all cores, as the CLI's --threads)]
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "image/image.h"
#include "math/vecmath.h"
#include "util/parallel.h"

using namespace pbgi;

namespace {

double cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

float noise(uint32_t i) { return u32_to_unit(hash_u32(i)); }

// Smooth shading plus Monte Carlo-like noise, so the compressors see what renders give them.
Image render_like(int size, bool extremes) {
    Image img(size, size);
    for (const char* name : {"direct", "indirect", "albedo"}) img.add_aov(name, {"R", "G", "B"});
    img.add_aov("normal", {"X", "Y", "Z"});
    img.add_aov("depth", {"Z"});
    Aov* layers[4] = {&img.aovs[0], &img.aovs[1], &img.aovs[2], &img.aovs[3]};
    Aov& depth = img.aovs[4];
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const size_t i = size_t(y) * size_t(size) + size_t(x);
            const float u = float(x) / float(size), v = float(y) / float(size);
            const float n = 0.1f * noise(uint32_t(i));
            const Color c(0.6f * u + n, 0.5f * v + n, 0.3f + 0.2f * u * v + n);
            img.pixels[i] = c;
            for (int k = 0; k < 4; ++k)
                for (int ch = 0; ch < 3; ++ch)
                    layers[k]->data[i * 3 + size_t(ch)] = c[ch] * (0.25f + 0.25f * float(k));
            depth.data[i] = 2.0f + u + v;
        }
    if (extremes) {
        // Every float class the encoders must treat alike: non-finite (replaced by 0), beyond
        // half's range (saturated), half subnormals and the rounding of random exponents.
        const float special[] = {NAN,   INFINITY, -INFINITY, 1e6f,   -1e6f, 65504.0f, 65519.0f,
                                 6e-8f, 3e-5f,    -1e-7f,    1e-30f, 0.0f,  -0.0f};
        const size_t ns = sizeof(special) / sizeof(special[0]);
        for (size_t i = 0; i < img.pixels.size(); i += 97) {
            const uint32_t h = hash_u32(uint32_t(i) ^ 0x9e3779b9u);
            const float r = std::ldexp(noise(h), int(h % 60) - 40);
            img.pixels[i] = Color(special[i % ns], r, -r);
            img.aovs[0].data[i * 3] = special[(i + 5) % ns];
            depth.data[i] = special[(i + 3) % ns];
        }
    }
    return img;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    const int size = argc > 1 ? std::atoi(argv[1]) : 1024;
    const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 5;
    const std::string folder = argc > 3 && std::string(argv[3]) != "-" ? argv[3] : "";
    const int threads = argc > 4 ? std::atoi(argv[4]) : 0;
    ThreadLimit limit(threads);
    const Image img = render_like(size, false);
    struct Case {
        const char* name;
        ImageFormat format;
        bool half;
    } cases[] = {{"exr_float", ImageFormat::Exr, false},
                 {"exr_half", ImageFormat::Exr, true},
                 {"png", ImageFormat::Png, false}};
    std::printf("{\"size\": %d, \"channels\": 16, \"repeats\": %d, \"threads\": %d", size, repeats,
                max_threads());
    for (const Case& c : cases) {
        EncodeOptions opt;
        opt.format = c.format;
        opt.half = c.half;
        std::vector<double> ms;
        size_t bytes = 0;
        for (int r = 0; r < repeats; ++r) {
            const double t0 = cpu_ms();
            bytes = encode_image(img, opt).size();
            ms.push_back(cpu_ms() - t0);
        }
        std::printf(", \"%s_cpu_ms\": %.1f, \"%s_bytes\": %zu", c.name, median(ms), c.name, bytes);
        if (!folder.empty()) {
            const std::string ext = c.format == ImageFormat::Png ? ".png" : ".exr";
            write_image(render_like(size, true), folder + "/" + c.name + ext, opt);
        }
    }
    std::printf("}\n");
    return 0;
}
