// The cost of one gather (Step II's inner loop), single-threaded, on a baked scene's own cloud:
// every surfel-th receiver of the cloud (its position and normal, as Step I's bounces gather).
// Prints one JSON line per setting: ms per gather (median of the repeats, thread CPU time),
// nodes visited and splats per gather, and the mean irradiance (a checksum of what changed).
// Usage: pbgi_gather_bench [scene.gltf] [receivers] [repeats]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "gather/gather.h"
#include "render/bake.h"
#include "render/prepared_scene.h"
#include "render/settings.h"
#include "scene/gltf_loader.h"

using namespace pbgi;

namespace {

double thread_cpu_seconds() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

void run(const PreparedScene& prepared, const char* name, const RenderSettings& settings,
         int receivers, int repeats) {
    const auto baked = bake_point_cloud(prepared, settings);
    const PointCloud& cloud = baked->cloud;
    const size_t n = cloud.size();
    const size_t stride = std::max<size_t>(1, n / size_t(receivers));
    Gatherer g(baked->octree, cloud, gather_options(settings));
    std::vector<double> ms;
    GatherStats stats;
    double mean = 0.0;
    int count = 0;
    for (int r = 0; r < repeats; ++r) {
        GatherStats s;
        double sum = 0.0;
        count = 0;
        const double t0 = thread_cpu_seconds();
        for (size_t i = 0; i < n; i += stride, ++count) {
            const Color e = g.irradiance(cloud.positions[i], cloud.normals[i], &s);
            sum += double(e.x + e.y + e.z);
        }
        ms.push_back(1e3 * (thread_cpu_seconds() - t0) / count);
        stats = s;
        mean = sum / (3.0 * count);
    }
    std::sort(ms.begin(), ms.end());
    const double g_count = double(stats.gathers);
    std::printf(
        "{\"setting\": \"%s\", \"surfels\": %zu, \"receivers\": %d, \"ms_per_gather\": %.5f, "
        "\"ms_min\": %.5f, \"nodes_visited\": %.1f, \"clusters\": %.1f, \"surfels_splatted\": "
        "%.1f, \"near_exact\": %.1f, \"mean_irradiance\": %.6f}\n",
        name, n, count, ms[ms.size() / 2], ms.front(), double(stats.nodes_visited) / g_count,
        double(stats.clusters_splatted) / g_count, double(stats.surfels_splatted) / g_count,
        double(stats.near_field_exact) / g_count, mean);
    std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
    const std::string path = argc > 1 ? argv[1] : "examples/cornell.gltf";
    const int receivers = argc > 2 ? std::atoi(argv[2]) : 2000;
    const int repeats = argc > 3 ? std::atoi(argv[3]) : 5;
    PreparedScene prepared(load_gltf_file(path));
    RenderSettings defaults;
    run(prepared, "default", defaults, receivers, repeats);
    RenderSettings preview = parse_settings({{"preset", "preview"}});
    run(prepared, "preview", preview, receivers, repeats);
    return 0;
}
