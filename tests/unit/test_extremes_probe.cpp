#include <catch2/catch.hpp>
#include <cstdio>
#include "gather/gather.h"
#include "render/bake.h"
#include "support/scenes.h"
using namespace pbgi;
using namespace pbgi::test;
static Camera cam() {
    Camera c;
    c.position = Vec3(0.1f, -0.2f, 0.15f);
    c.forward = glm::normalize(Vec3(0.4f, 0.3f, -1.0f));
    c.up = glm::normalize(glm::cross(glm::cross(c.forward, Vec3(0, 1, 0)), c.forward));
    c.yfov = 1.2f;
    return c;
}
static double fe(double rho, int b) { double s = 0, t = 1; for (int k = 0; k <= b + 1; ++k, t *= rho) s += t; return s; }
TEST_CASE("probe furnace", "[.probe1]") {
    for (int64_t n : {3000, 12000})
    for (int mode : {0, 1})
    for (int b : {1, 5, 10, 20, 50}) {
        RenderSettings s; s.bounces = b; s.surfel_count = n; s.area_lights = mode ? AreaLightMode::Surfels : AreaLightMode::Sampled;
        Image img = render_scene(furnace_box(0.999f, 1.0f), cam(), 12, 12, s).image;
        double e = fe(0.999, b);
        printf("n %lld mode %d b %d mean %g exp %g rel %g\n", (long long)n, mode, b, image_mean(img).x, e, image_mean(img).x / e - 1);
    }
}
TEST_CASE("probe mb", "[.probe2]") {
    for (int res : {1, 2, 3, 4, 8}) for (int mode : {0, 1}) {
        RenderSettings s; s.bounces = 2; s.surfel_count = 3000; s.microbuffer_res = res; s.area_lights = mode ? AreaLightMode::Surfels : AreaLightMode::Sampled;
        Image img = render_scene(furnace_box(0.5f, 1.0f), cam(), 12, 12, s).image;
        printf("res %d mode %d mean %g exp %g\n", res, mode, image_mean(img).x, fe(0.5, 2));
    }
}
TEST_CASE("probe crease", "[.probe3]") {
    Scene scene = furnace_box(0.5f, 1.0f);
    PreparedScene prepared(scene);
    RenderSettings s; s.bounces = 1; s.surfel_count = 3000; s.area_lights = AreaLightMode::Surfels;
    auto baked = bake_point_cloud(prepared, s);
    Gatherer g(baked->octree, baked->cloud, gather_options(s));
    for (float eps : {0.0f, 1e-7f, 1e-5f, 1e-3f, 1e-2f, 0.05f, 0.1f, 0.3f}) {
        Vec3 b = glm::normalize(Vec3(1,1,0));
        printf("eps %g  xn %g yn %g bis %g  corner %g bis-in %g\n", eps, g.irradiance(Vec3(-1, -1 + eps, 0.3f), Vec3(1,0,0)).x / (M_PI*1.5),
            g.irradiance(Vec3(-1 + eps, -1, 0.3f), Vec3(0,1,0)).x / (M_PI*1.5),
            g.irradiance(Vec3(-1, -1, 0.3f), b).x / (M_PI*1.5),
            g.irradiance(Vec3(-1+eps, -1+eps, -1+eps), Vec3(0,0,1)).x / (M_PI*1.5),
            g.irradiance(Vec3(-1+eps, -1+eps, 0.3f), b).x / (M_PI*1.5));
    }
    for (int i : {0, 1000, 2000}) printf("surfel %d %g\n", i, g.irradiance(baked->cloud.positions[i], baked->cloud.normals[i]).x / (M_PI*1.5));
}
