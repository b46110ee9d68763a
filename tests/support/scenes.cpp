#include "support/scenes.h"

#include <cmath>

namespace pbgi::test {

Scene plane_scene(float albedo, float size) {
    Scene s;
    Material m;
    m.base_color = Color(albedo);
    m.metallic = 0.0f;
    uint32_t mat = s.add_material(m);
    float h = 0.5f * size;
    s.add_quad({-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}, mat);
    return s;
}

Scene furnace_box(float rho, float le, float h) {
    Scene s;
    Material m;
    m.base_color = Color(rho);
    m.emissive = Color(le);
    m.metallic = 0.0f;
    uint32_t mat = s.add_material(m);
    // Eight corners; each face listed counter-clockwise as seen from inside.
    Vec3 c[8];
    for (int i = 0; i < 8; ++i) c[i] = Vec3(i & 1 ? h : -h, i & 2 ? h : -h, i & 4 ? h : -h);
    s.add_quad(c[0], c[1], c[3], c[2], mat);  // z = -h, faces +z
    s.add_quad(c[4], c[6], c[7], c[5], mat);  // z = +h, faces -z
    s.add_quad(c[0], c[4], c[5], c[1], mat);  // y = -h, faces +y
    s.add_quad(c[2], c[3], c[7], c[6], mat);  // y = +h, faces -y
    s.add_quad(c[0], c[2], c[6], c[4], mat);  // x = -h, faces +x
    s.add_quad(c[1], c[5], c[7], c[3], mat);  // x = +h, faces -x
    s.finalize();
    return s;
}

Scene parallel_squares(float s, float d, float rho, float le, bool plate) {
    Scene sc;
    Material recv;
    recv.base_color = Color(rho);
    recv.metallic = 0.0f;
    Material emit;
    emit.base_color = Color(0.0f);
    emit.emissive = Color(le);
    emit.metallic = 0.0f;
    uint32_t mr = sc.add_material(recv), me = sc.add_material(emit);
    float h = 0.5f * s;
    sc.add_quad({-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}, mr);  // faces +z
    sc.add_quad({-h, -h, d}, {-h, h, d}, {h, h, d}, {h, -h, d}, me);  // faces -z
    if (plate) {
        Material pm;
        pm.base_color = Color(0.5f);
        pm.metallic = 0.0f;
        pm.double_sided = true;
        uint32_t mp = sc.add_material(pm);
        float p = 0.75f * s, z = 0.5f * d;
        sc.add_quad({-p, -p, z}, {p, -p, z}, {p, p, z}, {-p, p, z}, mp);
    }
    sc.finalize();
    return sc;
}

Camera top_down_camera(float height, float half) {
    Camera c;
    c.orthographic = true;
    c.position = Vec3(0, 0, height);
    c.forward = Vec3(0, 0, -1);
    c.up = Vec3(0, 1, 0);
    c.xmag = half;
    c.ymag = half;
    return c;
}

Camera inside_box_camera() {
    Camera c;
    c.position = Vec3(0.1f, -0.2f, 0.15f);
    c.forward = glm::normalize(Vec3(0.4f, 0.3f, -1.0f));
    c.up = glm::normalize(glm::cross(glm::cross(c.forward, Vec3(0, 1, 0)), c.forward));
    c.yfov = 1.2f;
    return c;
}

namespace {
Material diffuse(Color albedo) {
    Material m;
    m.base_color = albedo;
    m.metallic = 0.0f;  // glTF's default is 1: diffuse walls must say 0
    return m;
}
Material glossy(Color base, float metallic, float roughness) {
    Material m;
    m.base_color = base;
    m.metallic = metallic;
    m.roughness = roughness;
    return m;
}
}  // namespace

Scene glossy_panel_scene(float metallic, float roughness, Color base) {
    Scene s;
    const uint32_t panel = s.add_material(glossy(base, metallic, roughness));
    const uint32_t white = s.add_material(diffuse(Color(0.8f)));
    const uint32_t red = s.add_material(diffuse(Color(0.7f, 0.15f, 0.1f)));
    const uint32_t green = s.add_material(diffuse(Color(0.15f, 0.6f, 0.1f)));
    s.add_quad({-0.5f, -0.5f, 0}, {0.5f, -0.5f, 0}, {0.5f, 0.5f, 0}, {-0.5f, 0.5f, 0}, panel);
    s.add_quad({-1.5f, 1, 0}, {1.5f, 1, 0}, {1.5f, 1, 2}, {-1.5f, 1, 2}, white);  // faces -y
    s.add_quad({-1.5f, -1.5f, 0}, {-1.5f, 1, 0}, {-1.5f, 1, 2}, {-1.5f, -1.5f, 2},
               red);  // faces +x
    s.add_quad({1.5f, -1.5f, 0}, {1.5f, -1.5f, 2}, {1.5f, 1, 2}, {1.5f, 1, 0},
               green);  // faces -x
    PunctualLight spot;
    spot.type = LightType::Spot;
    spot.position = Vec3(0.0f, -1.0f, 1.2f);
    spot.direction = glm::normalize(-spot.position);
    spot.intensity = Color(6.0f);
    spot.inner_cone = 0.25f;
    spot.outer_cone = 0.4f;
    s.lights.push_back(spot);
    PunctualLight fill;
    fill.position = Vec3(0.0f, 0.3f, 1.9f);
    fill.intensity = Color(2.0f);
    s.lights.push_back(fill);
    s.finalize();
    return s;
}

Camera glossy_panel_camera() {
    Camera c;
    c.position = Vec3(0.0f, -1.6f, 1.0f);
    c.forward = glm::normalize(-c.position);
    c.up = glm::normalize(glm::cross(glm::cross(c.forward, Vec3(0, 0, 1)), c.forward));
    c.yfov = 0.5f;
    return c;
}

Scene glossy_floor_box(float metallic, float roughness, float le) {
    Scene s;
    const uint32_t floor = s.add_material(glossy(Color(0.8f), metallic, roughness));
    const uint32_t white = s.add_material(diffuse(Color(0.75f)));
    const uint32_t red = s.add_material(diffuse(Color(0.63f, 0.065f, 0.05f)));
    const uint32_t green = s.add_material(diffuse(Color(0.14f, 0.45f, 0.09f)));
    Material lamp = diffuse(Color(0.0f));
    lamp.emissive = Color(le);
    const uint32_t light = s.add_material(lamp);
    s.add_quad({-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}, floor);  // faces +z
    s.add_quad({-1, -1, 2}, {-1, 1, 2}, {1, 1, 2}, {1, -1, 2}, white);  // ceiling, faces -z
    s.add_quad({-1, 1, 0}, {1, 1, 0}, {1, 1, 2}, {-1, 1, 2}, white);    // back, faces -y
    s.add_quad({-1, -1, 0}, {-1, 1, 0}, {-1, 1, 2}, {-1, -1, 2}, red);  // left, faces +x
    s.add_quad({1, -1, 0}, {1, -1, 2}, {1, 1, 2}, {1, 1, 0}, green);    // right, faces -x
    const float h = 0.25f, z = 1.99f;
    s.add_quad({-h, -h, z}, {-h, h, z}, {h, h, z}, {h, -h, z}, light);  // faces -z
    s.finalize();
    return s;
}

Camera glossy_floor_camera() {
    Camera c;
    c.position = Vec3(0.0f, -3.2f, 1.0f);
    c.forward = Vec3(0.0f, 1.0f, 0.0f);
    c.up = Vec3(0.0f, 0.0f, 1.0f);
    c.yfov = 0.75f;
    return c;
}

double furnace_expected(double rho, int bounces) {
    double sum = 0.0, term = 1.0;
    for (int k = 0; k <= bounces + 1; ++k, term *= rho) sum += term;
    return sum;
}

RenderSettings glossy_pbgi_settings(int res) {
    RenderSettings s;
    s.bounces = 1;
    s.spp = 4;
    s.surfel_count = 20000;
    s.microbuffer_res = res;
    return s;
}

RenderSettings glossy_reference_settings(int spp, uint32_t seed) {
    RenderSettings s;
    s.seed = seed;
    s.method = RenderMethod::PathTrace;
    s.bounces = 1;
    s.spp = spp;
    return s;
}

RenderResult render_scene(const Scene& scene, const Camera& camera, int width, int height,
                          const RenderSettings& settings) {
    PreparedScene prepared(scene);
    RenderJob job;
    job.width = width;
    job.height = height;
    job.camera = camera;
    job.settings = settings;
    return render(prepared, job);
}

bool image_finite(const Image& image) {
    for (const Color& c : image.pixels)
        if (!all_finite(c)) return false;
    for (const Aov& a : image.aovs)
        for (float v : a.data)  // depth is +inf where nothing was hit, by design
            if (!std::isfinite(v) && !(a.keeps_infinity && v == INFINITY)) return false;
    for (float v : image.alpha)
        if (!(v >= 0.0f && v <= 1.0f)) return false;
    return true;
}

Color image_mean(const Image& image) {
    glm::dvec3 s(0.0);
    for (const Color& c : image.pixels) s += glm::dvec3(c);
    return Color(s / double(image.pixels.size()));
}

double view_factor_point_square(double s, double h) {
    double a = 0.5 * s / h, b = a;
    double ra = std::sqrt(1 + a * a), rb = std::sqrt(1 + b * b);
    double corner = (a / ra * std::atan(b / ra) + b / rb * std::atan(a / rb)) / (2 * M_PI);
    return 4 * corner;
}

}  // namespace pbgi::test
