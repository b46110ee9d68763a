// Lobe evaluations per second (the NDPBGI HRA's cost in the gather) and the merge/fit rates,
// single-threaded, printed as JSON. Usage: pbgi_vmf_bench [evaluations (millions)]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "math/vmf.h"

using namespace pbgi;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Vec3 direction(uint32_t i) {
    const float u = u32_to_unit(hash_u32(i)), v = u32_to_unit(hash_u32(i ^ 0x5bd1e995u));
    const float z = 2.0f * u - 1.0f, r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    return Vec3(r * std::cos(2.0f * kPi * v), r * std::sin(2.0f * kPi * v), z);
}

}  // namespace

int main(int argc, char** argv) {
    const long millions = argc > 1 ? std::atol(argv[1]) : 50;
    const size_t evals = size_t(std::max(1L, millions)) * 1000000;
    // 3 lobes per surfel as the default vmf_lobes, sharpness from 2 to 400.
    std::vector<VmfLobe> lobes(3 * 1024);
    for (size_t i = 0; i < lobes.size(); ++i)
        lobes[i] = {Color(0.5f, 0.4f, 0.3f), direction(uint32_t(i)), 2.0f + float(i % 200) * 2.0f};
    std::vector<Vec3> dirs(4096);
    for (size_t i = 0; i < dirs.size(); ++i) dirs[i] = direction(uint32_t(i + 99991));

    auto t0 = std::chrono::steady_clock::now();
    Color sum(0.0f);
    for (size_t i = 0; i < evals; ++i) sum += vmf_eval(lobes[i % lobes.size()], dirs[i & 4095]);
    const double t_eval = seconds_since(t0);

    // Reduce 8 lobes (a leaf of single-lobe surfels, or a node over 8 children) to 3.
    const size_t reductions = 200000;
    t0 = std::chrono::steady_clock::now();
    std::vector<VmfLobe> work;
    for (size_t r = 0; r < reductions; ++r) {
        work.assign(lobes.begin() + std::ptrdiff_t((r * 8) % (lobes.size() - 8)),
                    lobes.begin() + std::ptrdiff_t((r * 8) % (lobes.size() - 8) + 8));
        vmf_reduce(work, 3);
        sum += work[0].amplitude;
    }
    const double t_reduce = seconds_since(t0);

    GgxLobe g;
    g.alpha = 0.09f;
    const size_t fits = 2000000;
    (void)fit_ggx_lobe(g, Vec3(0, 0, 1), Color(1.0f));  // builds the fit table once
    t0 = std::chrono::steady_clock::now();
    for (size_t f = 0; f < fits; ++f) {
        Vec3 wi = direction(uint32_t(f));
        wi.z = std::abs(wi.z) + 1e-3f;
        sum += fit_ggx_lobe(g, glm::normalize(wi), Color(1.0f)).amplitude;
    }
    const double t_fit = seconds_since(t0);
    std::printf(
        "{\"lobe_evals_per_s\": %.4g, \"reductions_8_to_3_per_s\": %.4g, \"ggx_fits_per_s\": "
        "%.4g, \"bytes_per_lobe\": %zu, \"checksum\": %g}\n",
        double(evals) / t_eval, double(reductions) / t_reduce, double(fits) / t_fit,
        sizeof(VmfLobe), double(sum.x + sum.y + sum.z));
    return 0;
}
