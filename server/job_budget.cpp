#include "job_budget.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "api_error.h"

namespace pbgi::server {
namespace {

constexpr double kFourPi = 4.0 * 3.14159265358979323846;

std::string figure(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", v);
    return buf;
}

}  // namespace

SceneSize scene_size(const Json& info) {
    SceneSize s;
    s.triangles = info.value("triangles", int64_t(0));
    s.emitters = info.value("emitters", int64_t(0));
    s.lights = info.value("lights", int64_t(0));
    const Json b = info.value("bounds", Json());
    if (b.is_object() && b["min"].is_array() && b["max"].is_array() && b["min"].size() == 3 &&
        b["max"].size() == 3 && b["min"][0].is_number() && b["max"][0].is_number()) {
        double d[3];
        for (size_t i = 0; i < 3; ++i)
            d[i] = std::max(0.0, b["max"][i].get<double>() - b["min"][i].get<double>());
        s.bounds_area = 2.0 * (d[0] * d[1] + d[1] * d[2] + d[2] * d[0]);
    }
    return s;
}

JobEstimate estimate_job(const RenderSettings& s, int width, int height, const SceneSize& scene) {
    JobEstimate e;
    const double pixels = double(width) * double(height);
    const double samples = pixels * double(std::max(1, s.spp));
    const double direct =
        std::max(1.0, double(s.direct_samples) * double(scene.emitters) + double(scene.lights));
    double n =
        s.surfel_count > 0 ? double(s.surfel_count) : double(RenderSettings::kDefaultSurfels);
    if (s.surfel_spacing > 0.0) n = scene.bounds_area / (s.surfel_spacing * s.surfel_spacing);
    if (!s.group_small_triangles) n = std::max(n, double(scene.triangles));
    const double res = double(s.microbuffer_res);
    const double gather = 6.0 * res * res + 4.0 * kFourPi / std::max(1e-6, s.max_solid_angle);
    if (s.method == RenderMethod::PathTrace) {
        e.camera_work = samples * double(s.bounces + 1) * (1.0 + direct);
    } else {
        e.camera_work = samples * (1.0 + direct);
        if (needs_point_cloud(s)) {
            e.surfels = n;
            const double spacing = std::max(1.0, s.bounce_spacing);
            e.bake_work = n * (8.0 + direct + std::log2(n + 2.0)) +
                          double(std::max(0, s.bounces - 1)) * n / (spacing * spacing) * gather;
            const double gs = double(std::max(1, s.gather_spacing));
            e.camera_work += samples / (gs * gs) * gather;
        }
    }
    e.memory_bytes = 200.0 * double(scene.triangles) + 200.0 * e.surfels + 100.0 * pixels;
    return e;
}

Json estimate_json(const JobEstimate& e) {
    auto i = [](double v) { return int64_t(std::min(v, 9e18)); };
    return Json{{"work", i(e.work())},
                {"bake_work", i(e.bake_work)},
                {"camera_work", i(e.camera_work)},
                {"memory_bytes", i(e.memory_bytes)},
                {"surfels", i(e.surfels)}};
}

JobEstimate check_job_budget(const RenderSettings& s, int width, int height, const SceneSize& scene,
                             const JobBudget& budget) {
    const JobEstimate e = estimate_job(s, width, height, scene);
    const bool over_work = budget.max_work > 0 && e.work() > budget.max_work;
    const bool over_memory = budget.max_memory > 0 && e.memory_bytes > budget.max_memory;
    if (!over_work && !over_memory) return e;
    auto measure = [&](const JobEstimate& x) { return over_work ? x.work() : x.memory_bytes; };

    // The setting to lower: the one whose lowering to its default saves the most.
    struct Candidate {
        const char* where;
        std::string now;
        std::function<void(RenderSettings&, int&, int&)> lower;
    };
    const RenderSettings d;
    const std::vector<Candidate> candidates = {
        {"surfel_count", figure(e.surfels),
         [&](RenderSettings& x, int&, int&) {
             x.surfel_spacing = 0.0;
             x.surfel_count = std::min<int64_t>(
                 RenderSettings::kDefaultSurfels,
                 x.surfel_count > 0 ? x.surfel_count : RenderSettings::kDefaultSurfels);
         }},
        {"bounces", std::to_string(s.bounces),
         [&](RenderSettings& x, int&, int&) { x.bounces = std::min(x.bounces, d.bounces); }},
        {"direct_samples", std::to_string(s.direct_samples),
         [&](RenderSettings& x, int&, int&) {
             x.direct_samples = std::min(x.direct_samples, d.direct_samples);
         }},
        {"spp", std::to_string(s.spp),
         [&](RenderSettings& x, int&, int&) { x.spp = std::min(x.spp, d.spp); }},
        {"width", std::to_string(width) + "x" + std::to_string(height),
         [&](RenderSettings&, int& w, int& h) {
             w = std::min(w, 256);
             h = std::min(h, 256);
         }},
        {"microbuffer_res", std::to_string(s.microbuffer_res),
         [&](RenderSettings& x, int&, int&) {
             x.microbuffer_res = std::min(x.microbuffer_res, d.microbuffer_res);
         }},
    };
    const Candidate* best = nullptr;
    double best_saving = 0.0;
    for (const Candidate& c : candidates) {
        RenderSettings x = s;
        int w = width, h = height;
        c.lower(x, w, h);
        const double saving = measure(e) - measure(estimate_job(x, w, h, scene));
        if (saving > best_saving * 1.0000001) {
            best_saving = saving;
            best = &c;
        }
    }
    const std::string what =
        over_work ? "estimated work of " + figure(e.work()) + " units (bake " +
                        figure(e.bake_work) + ", camera " + figure(e.camera_work) +
                        ") exceeds --max-job-work " + figure(budget.max_work)
                  : "estimated memory of " + figure(e.memory_bytes) + " bytes exceeds " +
                        "--max-job-memory " + figure(budget.max_memory);
    if (!best)
        throw ApiError(422, "limit_exceeded",
                       what + "; the scene itself is too large for this daemon's limits", "scene");
    const std::string name = std::string(best->where) == "width" ? "width x height" : best->where;
    throw ApiError(422, "limit_exceeded", what + "; lower " + name + " (now " + best->now + ")",
                   best->where);
}

}  // namespace pbgi::server
