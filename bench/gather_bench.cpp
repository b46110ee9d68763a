// The cost of one gather (Step II's inner loop), single-threaded, on a baked scene's own cloud:
// every surfel-th receiver of the cloud (its position and normal, as Step I's bounces gather).
// Prints one JSON line per setting: ms per gather (median of the repeats, thread CPU time),
// nodes visited and splats per gather, and the mean irradiance (a checksum of what changed).
// Usage: pbgi_gather_bench [scene.gltf] [receivers] [repeats] [default|preview|both]
//        pbgi_gather_bench --furnace [surfels] [key=value settings...]
// The furnace mode gathers at every surfel of a closed box of uniform radiance 1 (E / pi - 1
// should be 0); WORST=1 lists receivers below -0.8%, PIXELS=x,y,z the losing pixels of the
// receiver nearest (x, y, z).
#include <algorithm>
#include <cmath>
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

// A closed box of uniform radiance 1 seen from every surfel: each gather should return pi.
// Prints the mean and spread of E / pi - 1, and the mean by distance to the nearest crease.
void furnace(int64_t surfels, const RenderSettings& base) {
    Scene s;
    Material m;
    m.base_color = Color(0.5f);
    m.metallic = 0.0f;
    const uint32_t mat = s.add_material(m);
    Vec3 c[8];
    for (int i = 0; i < 8; ++i) c[i] = Vec3(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
    s.add_quad(c[0], c[1], c[3], c[2], mat);
    s.add_quad(c[4], c[6], c[7], c[5], mat);
    s.add_quad(c[0], c[4], c[5], c[1], mat);
    s.add_quad(c[2], c[3], c[7], c[6], mat);
    s.add_quad(c[0], c[2], c[6], c[4], mat);
    s.add_quad(c[1], c[5], c[7], c[3], mat);
    s.finalize();
    PreparedScene prepared(std::move(s));
    RenderSettings settings = base;
    settings.surfel_count = surfels;
    settings.bounces = 0;
    auto geometry = bake_geometry(prepared, settings);
    PointCloud cloud = geometry->cloud;
    Octree octree = geometry->octree;
    std::fill(cloud.reflected.begin(), cloud.reflected.end(), Color(1.0f));
    std::fill(cloud.emission.begin(), cloud.emission.end(), Color(0.0f));
    octree.set_sh_options(settings.cluster_sh, float(settings.sh_tolerance));
    octree.update_radiance(cloud, false);
    Gatherer g(octree, cloud, gather_options(settings));
    const double spacing = std::sqrt(8.0 * 3.0 / double(cloud.size()));  // wall area / surfels
    double sum = 0.0, lo = 1e30, hi = -1e30;
    double band_sum[6] = {}, band_n[6] = {};
    for (size_t i = 0; i < cloud.size(); ++i) {
        const Vec3 p = cloud.positions[i], n = cloud.normals[i];
        const double e = double(g.irradiance(p, n).x) / M_PI - 1.0;
        sum += e;
        if (std::getenv("WORST") && e < -0.008)
            std::printf("worst %.4f at %g %g %g n %g %g %g\n", e, p.x, p.y, p.z, n.x, n.y, n.z);
        lo = std::min(lo, e);
        hi = std::max(hi, e);
        // Distance to the nearest other wall: 1 - the largest |coordinate| off the normal axis.
        float crease = 1e30f;
        for (int a = 0; a < 3; ++a)
            if (std::abs(n[a]) < 0.5f) crease = std::min(crease, 1.0f - std::abs(p[a]));
        const int band = std::min(5, int(double(crease) / spacing));
        band_sum[band] += e;
        band_n[band] += 1.0;
    }
    if (const char* who = std::getenv("PIXELS")) {
        // The pixels that lose most at the receiver nearest the given point.
        float x, y, z;
        std::sscanf(who, "%f,%f,%f", &x, &y, &z);
        size_t best = 0;
        for (size_t i = 0; i < cloud.size(); ++i)
            if (glm::length(cloud.positions[i] - Vec3(x, y, z)) <
                glm::length(cloud.positions[best] - Vec3(x, y, z)))
                best = i;
        const Vec3 p = cloud.positions[best], n = cloud.normals[best];
        const double e = double(g.irradiance(p, n).x) / M_PI - 1.0;
        std::printf("receiver %g %g %g n %g %g %g: %.5f\n", p.x, p.y, p.z, n.x, n.y, n.z, e);
        const Microbuffer& mb = g.microbuffer();
        const MicrobufferLayout& L = mb.layout();
        for (int px = 0; px < L.pixel_count; ++px) {
            const double loss = L.cos_weight[size_t(px)] * (1.0 - mb.radiance(px).x) / M_PI;
            if (std::abs(loss) > 1e-5)
                std::printf("px %d face %d i %d j %d cover %.3f rad %.4f depth %.3f loss %.5f\n",
                            px, px / (L.res * L.res), px % L.res, (px / L.res) % L.res,
                            mb.coverage(px), mb.radiance(px).x, mb.depth(px), loss);
        }
    }
    std::printf(
        "{\"furnace_surfels\": %zu, \"res\": %d, \"msa\": %g, \"mean\": %.5f, \"min\": %.4f, "
        "\"max\": %.4f, \"by_crease_spacing\": [",
        cloud.size(), settings.microbuffer_res, settings.max_solid_angle,
        sum / double(cloud.size()), lo, hi);
    for (int b = 0; b < 6; ++b)
        std::printf("%s[%.0f, %.5f]", b ? ", " : "", band_n[b],
                    band_n[b] > 0 ? band_sum[b] / band_n[b] : 0.0);
    std::printf("]}\n");
}

}  // namespace

int main(int argc, char** argv) {
    if (argc > 1 && std::string(argv[1]) == "--furnace") {
        std::vector<std::pair<std::string, std::string>> pairs;
        for (int i = 3; i < argc; ++i) {
            const std::string kv = argv[i];
            const size_t eq = kv.find('=');
            pairs.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
        }
        furnace(argc > 2 ? std::atoll(argv[2]) : 3000, parse_settings(pairs));
        return 0;
    }
    const std::string path = argc > 1 ? argv[1] : "examples/cornell.gltf";
    const int receivers = argc > 2 ? std::atoi(argv[2]) : 2000;
    const int repeats = argc > 3 ? std::atoi(argv[3]) : 5;
    const std::string which = argc > 4 ? argv[4] : "both";
    PreparedScene prepared(load_gltf_file(path));
    if (which != "preview") run(prepared, "default", RenderSettings{}, receivers, repeats);
    if (which != "default")
        run(prepared, "preview", parse_settings({{"preset", "preview"}}), receivers, repeats);
    return 0;
}
