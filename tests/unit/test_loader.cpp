// glTF loader tests: known answers for geometry, materials, lights and cameras, then hostile
// files that must each end in InvalidScene naming the glTF path, never in a crash or a read
// outside the scene folder.
#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <limits>

#include "scene/gltf_loader.h"
#include "support/gltf_writer.h"
#include "util/error.h"

using namespace pbgi;
using namespace pbgi::test;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {

using P3 = std::array<float, 3>;
using P2 = std::array<float, 2>;

Scene load_text(const std::string& s, const LoadLimits& limits = {}) {
    return load_gltf_memory(reinterpret_cast<const uint8_t*>(s.data()), s.size(), limits);
}

Scene load_bytes(const std::vector<uint8_t>& b, const LoadLimits& limits = {}) {
    return load_gltf_memory(b.data(), b.size(), limits);
}

bool near(const Vec3& a, const Vec3& b, float eps = 1e-5f) { return glm::length(a - b) <= eps; }

// A fresh temporary folder, removed with everything in it when the test ends.
struct TempDir {
    fs::path path;
    TempDir() {
        static std::atomic<int> counter{0};
        path = fs::temp_directory_path() /
               ("pbgi-loader-" + std::to_string(getpid()) + "-" + std::to_string(counter++));
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    std::string operator/(const std::string& name) const { return (path / name).string(); }
};

// One triangle (0,0,0), (1,0,0), (0,1,0) facing +z in node 0 of scene 0. Accessors: 0 POSITION,
// 1 NORMAL, 2 indices; bufferViews likewise.
GltfWriter one_triangle() {
    GltfWriter w;
    int mesh = w.add_mesh({P3{0, 0, 0}, P3{1, 0, 0}, P3{0, 1, 0}}, {0, 1, 2}, -1,
                          {P3{0, 0, 1}, P3{0, 0, 1}, P3{0, 0, 1}});
    int node = w.add("nodes", {{"mesh", mesh}});
    w.add_scene({node});
    return w;
}

// A box of half size h around c with outward faces and per-face uvs: 24 vertices, 12 triangles.
int add_box(GltfWriter& w, const Vec3& c, float h, int material) {
    std::vector<P3> pos, nrm;
    std::vector<P2> uv;
    std::vector<uint32_t> idx;
    // (n, u, v) with u x v = n, so u-then-v corners run counter-clockwise seen from outside.
    const Vec3 axes[6][3] = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}},
                             {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}}, {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}},
                             {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}}, {{0, 0, -1}, {0, 1, 0}, {1, 0, 0}}};
    const float corner[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (const auto& f : axes) {
        uint32_t base = uint32_t(pos.size());
        for (const auto& k : corner) {
            Vec3 p = c + h * (f[0] + k[0] * f[1] + k[1] * f[2]);
            pos.push_back({p.x, p.y, p.z});
            nrm.push_back({f[0].x, f[0].y, f[0].z});
            uv.push_back({0.5f * (k[0] + 1), 0.5f * (k[1] + 1)});
        }
        for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) idx.push_back(base + i);
    }
    return w.add_mesh(pos, idx, material, nrm, uv);
}

// 2x2 sRGB texture: red, green / blue, grey 128.
std::vector<uint8_t> test_png() {
    return encode_png(2, 2, {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 128, 128, 128, 255});
}

GltfWriter textured_box(bool image_data_uri) {
    GltfWriter w;
    int image = w.add_png(test_png(), image_data_uri);
    int sampler = w.add("samplers", {{"wrapS", 33071}, {"wrapT", 33071}});
    int tex = w.add("textures", {{"source", image}, {"sampler", sampler}});
    int mat = w.add("materials", {{"name", "textured"},
                                  {"pbrMetallicRoughness",
                                   {{"baseColorFactor", {1.0, 0.5, 1.0, 1.0}},
                                    {"baseColorTexture", {{"index", tex}}},
                                    {"metallicFactor", 0.0},
                                    {"roughnessFactor", 0.75},
                                    {"metallicRoughnessTexture", {{"index", tex}}}}}});
    int mesh = add_box(w, Vec3(0.0f), 1.0f, mat);
    w.add_scene({w.add("nodes", {{"mesh", mesh}})});
    return w;
}

void require_same(const Scene& a, const Scene& b) {
    REQUIRE(a.positions.size() == b.positions.size());
    REQUIRE(a.triangles.size() == b.triangles.size());
    for (size_t i = 0; i < a.positions.size(); ++i) {
        REQUIRE(a.positions[i] == b.positions[i]);
        REQUIRE(a.normals[i] == b.normals[i]);
        REQUIRE(a.uvs[i] == b.uvs[i]);
    }
    REQUIRE(a.triangles == b.triangles);
    REQUIRE(a.triangle_material == b.triangle_material);
    REQUIRE(a.materials.size() == b.materials.size());
    REQUIRE(a.textures.size() == b.textures.size());
    for (size_t t = 0; t < a.textures.size(); ++t)
        REQUIRE(a.textures[t].texels == b.textures[t].texels);
}

void put_u32(std::vector<uint8_t>& b, size_t at, uint32_t v) {
    for (int k = 0; k < 4; ++k) b[at + k] = uint8_t(v >> (8 * k));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Known answers

TEST_CASE("loader: textured box decodes sRGB and samples bilinearly", "[loader]") {
    Scene s = load_text(textured_box(false).gltf_text());
    REQUIRE(s.stats.triangles == 12);
    REQUIRE(s.materials.size() == 1);
    const Material& m = s.materials[0];
    REQUIRE(m.metallic == 0.0f);
    REQUIRE(m.roughness == Approx(0.75f));
    REQUIRE(m.base_color_texture >= 0);
    REQUIRE(m.metallic_roughness_texture >= 0);
    // One image used as colour (sRGB-decoded) and as data (kept linear): two textures.
    REQUIRE(s.textures.size() == 2);
    const Texture& color = s.textures[size_t(m.base_color_texture)];
    const Texture& data = s.textures[size_t(m.metallic_roughness_texture)];
    REQUIRE(color.width == 2);
    REQUIRE(color.height == 2);
    REQUIRE(color.wrap_s == WrapMode::ClampToEdge);
    REQUIRE(color.texels[0].x == Approx(1.0f));
    REQUIRE(color.texels[3].x == Approx(0.2158605f).epsilon(1e-4));  // sRGB 128 -> linear
    REQUIRE(color.texels[3].w == Approx(1.0f));
    REQUIRE(data.texels[3].y == Approx(128.0f / 255.0f));

    // uv (0.5, 0.5) lies between all four texel centres: the bilinear value is their mean.
    const float g = srgb_to_linear(128.0f / 255.0f);
    SurfaceSample ss = evaluate_material(s, 0, Vec2(0.5f, 0.5f));
    REQUIRE(ss.albedo.x == Approx((1.0f + g) / 4.0f).epsilon(1e-4));
    REQUIRE(ss.albedo.y == Approx(0.5f * (1.0f + g) / 4.0f).epsilon(1e-4));
    REQUIRE(ss.albedo.z == Approx((1.0f + g) / 4.0f).epsilon(1e-4));
    // uv (0.25, 0.75) is texel (0, 1)'s centre: pure blue.
    ss = evaluate_material(s, 0, Vec2(0.25f, 0.75f));
    REQUIRE(near(ss.albedo, Vec3(0, 0, 1), 1e-4f));
}

TEST_CASE("loader: node hierarchy with TRS and matrix flattens to world space", "[loader]") {
    GltfWriter w;
    int mesh = w.add_mesh({P3{0, 0, 0}, P3{1, 0, 0}, P3{0, 1, 0}}, {}, -1,
                          {P3{0, 0, 1}, P3{0, 0, 1}, P3{0, 0, 1}});
    const double s45 = std::sqrt(0.5);
    // Child: matrix translating by +x (column-major).
    int child = w.add(
        "nodes", {{"mesh", mesh}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 0, 0, 1}}});
    // Parent: T(1,2,3) R_z(90 deg) S(2).
    int parent = w.add("nodes", {{"children", {child}},
                                 {"translation", {1, 2, 3}},
                                 {"rotation", {0, 0, s45, s45}},
                                 {"scale", {2, 2, 2}}});
    // Mirror: scale -1 in x flips the winding.
    int mirror =
        w.add("nodes", {{"mesh", mesh}, {"scale", {-1, 1, 1}}, {"translation", {0, 0, 5}}});
    w.add_scene({parent, mirror});
    Scene s = load_text(w.gltf_text());
    REQUIRE(s.stats.triangles == 2);
    const glm::uvec3 t = s.triangles[0];
    REQUIRE(near(s.positions[t.x], Vec3(1, 4, 3)));
    REQUIRE(near(s.positions[t.y], Vec3(1, 6, 3)));
    REQUIRE(near(s.positions[t.z], Vec3(-1, 4, 3)));
    REQUIRE(near(s.normals[t.x], Vec3(0, 0, 1)));
    // The mirrored instance keeps its front on the side the transformed normal points to.
    for (uint32_t tri = 0; tri < 2; ++tri) {
        Vec3 n = s.normals[s.triangles[tri].x];
        REQUIRE(glm::dot(s.triangle_cross(tri), n) > 0.0f);
    }
    REQUIRE(near(s.positions[s.triangles[1].x], Vec3(0, 0, 5)));
}

TEST_CASE("loader: GLB and .gltf, from memory and from file, give the same scene", "[loader]") {
    TempDir dir;
    GltfWriter w = textured_box(true);
    Scene ref = load_text(w.gltf_text());
    require_same(ref, load_bytes(w.glb_bytes()));
    w.write_gltf(dir / "box.gltf");
    w.write_glb(dir / "box.glb");
    w.write_gltf_external(dir / "box_ext.gltf", "box data.bin", "box%20data.bin");
    require_same(ref, load_gltf_file(dir / "box.gltf"));
    require_same(ref, load_gltf_file(dir / "box.glb"));
    require_same(ref, load_gltf_file(dir / "box_ext.gltf"));
    REQUIRE(fs::exists(dir / "box data.bin"));

    // An external image beside the file loads too; from memory it is refused.
    GltfWriter e = textured_box(true);
    e.doc["images"][0] = {{"uri", "tex.png"}};
    write_file(dir / "tex.png", test_png());
    e.write_gltf(dir / "box_img.gltf");
    require_same(ref, load_gltf_file(dir / "box_img.gltf"));
    REQUIRE_THROWS_WITH(load_text(e.gltf_text()),
                        Contains("images[0]") && Contains("loading from memory"));
}

TEST_CASE("loader: missing normals are computed area-weighted per vertex", "[loader]") {
    GltfWriter w;
    // Triangle 0 lies in z = 0 (area 2, normal +z); triangle 1 in x = 0 (area 1, normal +x);
    // they share vertices 0 and 2.
    int mesh =
        w.add_mesh({P3{0, 0, 0}, P3{2, 0, 0}, P3{0, 2, 0}, P3{0, 0, -1}}, {0, 1, 2, 0, 3, 2});
    w.add_scene({w.add("nodes", {{"mesh", mesh}})});
    Scene s = load_text(w.gltf_text());
    REQUIRE(s.stats.triangles == 2);
    const Vec3 shared = glm::normalize(Vec3(2, 0, 4));
    REQUIRE(near(s.normals[0], shared));
    REQUIRE(near(s.normals[2], shared));
    REQUIRE(near(s.normals[1], Vec3(0, 0, 1)));
    REQUIRE(near(s.normals[3], Vec3(1, 0, 0)));
}

TEST_CASE("loader: punctual lights and cameras are placed by their nodes", "[loader]") {
    GltfWriter w;
    const double s45 = std::sqrt(0.5);
    w.doc["extensionsUsed"] = {"KHR_lights_punctual"};
    w.doc["extensions"]["KHR_lights_punctual"]["lights"] = {
        {{"type", "point"}, {"color", {1.0, 0.5, 0.25}}, {"intensity", 10.0}},
        {{"type", "spot"},
         {"intensity", 2.0},
         {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.5}}}},
        {{"type", "directional"}, {"intensity", 3.0}}};
    w.add("cameras", {{"type", "perspective"}, {"perspective", {{"yfov", 0.7}, {"znear", 0.01}}}});
    w.add("cameras",
          {{"type", "orthographic"},
           {"orthographic", {{"xmag", 2.0}, {"ymag", 1.5}, {"znear", 0.0}, {"zfar", 10.0}}}});
    auto light = [](int i) { return Json{{"KHR_lights_punctual", {{"light", i}}}}; };
    // 0: parent of the point and spot lights.
    w.add("nodes", {{"translation", {1, 0, 0}}, {"children", {2, 3}}});
    // 1: perspective camera at the Cornell eye, turned to look down +z.
    w.add("nodes",
          {{"camera", 0}, {"translation", {0.278, 0.273, -0.8}}, {"rotation", {0, 1, 0, 0}}});
    w.add("nodes", {{"translation", {0, 2, 3}}, {"extensions", light(0)}});
    w.add("nodes", {{"rotation", {-s45, 0, 0, s45}}, {"extensions", light(1)}});
    // 4: orthographic camera looking straight down.
    w.add("nodes", {{"camera", 1}, {"translation", {0, 5, 0}}, {"rotation", {-s45, 0, 0, s45}}});
    w.add("nodes", {{"extensions", light(2)}});
    w.add_scene({4, 1, 0, 5});
    Scene s = load_text(w.gltf_text());

    REQUIRE(s.cameras.size() == 2);
    const Camera& persp = s.cameras[0];  // node 1 comes before node 4
    REQUIRE_FALSE(persp.orthographic);
    REQUIRE(near(persp.position, Vec3(0.278f, 0.273f, -0.8f)));
    REQUIRE(near(persp.forward, Vec3(0, 0, 1)));
    REQUIRE(near(persp.up, Vec3(0, 1, 0)));
    REQUIRE(persp.yfov == Approx(0.7f));
    REQUIRE(persp.aspect == 0.0f);
    const Camera& ortho = s.cameras[1];
    REQUIRE(ortho.orthographic);
    REQUIRE(near(ortho.position, Vec3(0, 5, 0)));
    REQUIRE(near(ortho.forward, Vec3(0, -1, 0)));
    REQUIRE(near(ortho.up, Vec3(0, 0, -1)));
    REQUIRE(ortho.xmag == 2.0f);
    REQUIRE(ortho.ymag == 1.5f);

    REQUIRE(s.lights.size() == 3);
    REQUIRE(s.lights[0].type == LightType::Point);
    REQUIRE(near(s.lights[0].position, Vec3(1, 2, 3)));
    REQUIRE(near(s.lights[0].intensity, Vec3(10, 5, 2.5f)));
    REQUIRE(s.lights[1].type == LightType::Spot);
    REQUIRE(near(s.lights[1].position, Vec3(1, 0, 0)));
    REQUIRE(near(s.lights[1].direction, Vec3(0, -1, 0)));
    REQUIRE(s.lights[1].inner_cone == Approx(0.2f));
    REQUIRE(s.lights[1].outer_cone == Approx(0.5f));
    REQUIRE(s.lights[2].type == LightType::Directional);
    REQUIRE(near(s.lights[2].direction, Vec3(0, 0, -1)));
    REQUIRE(near(s.lights[2].intensity, Vec3(3.0f)));
}

TEST_CASE("loader: the scene property picks the scene, scene 0 otherwise", "[loader]") {
    GltfWriter w;
    int mesh = w.add_mesh({P3{0, 0, 0}, P3{1, 0, 0}, P3{0, 1, 0}}, {});
    int near_node = w.add("nodes", {{"mesh", mesh}});
    int far_node = w.add("nodes", {{"mesh", mesh}, {"translation", {10, 0, 0}}});
    w.add_scene({near_node});
    w.add_scene({far_node});  // becomes `scene`
    Scene s = load_text(w.gltf_text());
    REQUIRE(s.stats.triangles == 1);
    REQUIRE(s.bounds.lo.x == Approx(10.0f));
    w.doc.erase("scene");
    REQUIRE(load_text(w.gltf_text()).bounds.hi.x == Approx(1.0f));
    w.doc["scene"] = 5;
    REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("scene: scene 5 past the 2 scenes"));
}

TEST_CASE("loader: default material, emissive strength, skipped modes, dropped triangles",
          "[loader]") {
    GltfWriter w;
    w.doc["extensionsUsed"] = {"KHR_materials_emissive_strength"};
    int lamp =
        w.add("materials",
              {{"emissiveFactor", {1.0, 0.5, 0.0}},
               {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}});
    // Triangle 0 is fine; triangle 1 is degenerate (collinear) and must be dropped.
    int lit =
        w.add_mesh({P3{0, 0, 0}, P3{1, 0, 0}, P3{0, 1, 0}, P3{2, 0, 0}}, {0, 1, 2, 0, 1, 3}, lamp);
    int plain = w.add_mesh({P3{0, 0, 1}, P3{1, 0, 1}, P3{0, 1, 1}}, {});
    int lines = w.add_mesh({P3{0, 0, 2}, P3{1, 0, 2}}, {});
    w.doc["meshes"][size_t(lines)]["primitives"][0]["mode"] = 1;
    w.add_scene({w.add("nodes", {{"mesh", lit}}), w.add("nodes", {{"mesh", plain}}),
                 w.add("nodes", {{"mesh", lines}})});
    Scene s = load_text(w.gltf_text());
    REQUIRE(s.stats.triangles == 2);
    REQUIRE(s.stats.dropped_degenerate == 1);
    REQUIRE(s.stats.emissive_triangles == 1);
    REQUIRE(near(s.materials[0].emissive, Vec3(4, 2, 0)));
    const Material& def = s.materials[s.triangle_material[1]];
    REQUIRE(def.base_color == Vec3(1.0f));
    REQUIRE(def.metallic == 1.0f);
    REQUIRE(def.roughness == 1.0f);
    REQUIRE_FALSE(def.emits());
    bool warned = false;
    for (const std::string& msg : s.warnings)
        if (msg.find("meshes[2].primitives[0]") != std::string::npos &&
            msg.find("mode 1") != std::string::npos)
            warned = true;
    REQUIRE(warned);
}

TEST_CASE("loader: sparse accessors are applied and checked", "[loader]") {
    GltfWriter w = one_triangle();
    const uint16_t ids[2] = {1, 0};
    const float values[3] = {5, 0, 0};
    int iv = w.add_view(ids, sizeof ids);
    int vv = w.add_view(values, sizeof values);
    w.doc["accessors"][0]["sparse"] = {{"count", 1},
                                       {"indices", {{"bufferView", iv}, {"componentType", 5123}}},
                                       {"values", {{"bufferView", vv}}}};
    Scene s = load_text(w.gltf_text());
    REQUIRE(near(s.positions[1], Vec3(5, 0, 0)));
    REQUIRE(s.stats.triangles == 1);

    w.doc["accessors"][0]["sparse"]["count"] = 2;  // the second value runs past its view
    REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                        Contains("accessors[0].sparse.values") && Contains("past the end"));
    const uint16_t bad[2] = {7, 0};
    int bv = w.add_view(bad, sizeof bad);
    w.doc["accessors"][0]["sparse"] = {{"count", 1},
                                       {"indices", {{"bufferView", bv}, {"componentType", 5123}}},
                                       {"values", {{"bufferView", vv}}}};
    REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                        Contains("accessors[0].sparse.indices: index 7 past the 3 elements"));
}

TEST_CASE("loader: the bundled Cornell box", "[loader][cornell]") {
    Scene s = load_gltf_file(std::string(PBGI_SOURCE_DIR) + "/examples/cornell.gltf");
    REQUIRE(s.stats.triangles == 32);
    REQUIRE(s.stats.dropped_degenerate == 0);
    REQUIRE(s.stats.emissive_triangles == 2);
    REQUIRE(s.cameras.size() == 1);
    REQUIRE(near(s.cameras[0].position, Vec3(0.278f, 0.273f, -0.8f)));
    REQUIRE(near(s.cameras[0].forward, Vec3(0, 0, 1)));
    REQUIRE(s.cameras[0].aspect == 1.0f);
    REQUIRE(s.cameras[0].yfov == Approx(2.0 * std::atan(0.0125 / 0.035)));
    REQUIRE(near(s.bounds.lo, Vec3(0.0f), 1e-4f));
    REQUIRE(near(s.bounds.hi, Vec3(0.556f, 0.5488f, 0.5592f), 1e-4f));
    for (uint32_t tri : s.emissive_triangle_indices()) {
        const Material& m = s.materials[s.triangle_material[tri]];
        REQUIRE(near(m.emissive, Vec3(17, 12, 4), 1e-3f));
        REQUIRE_FALSE(m.double_sided);
        REQUIRE(glm::normalize(s.triangle_cross(tri)).y == Approx(-1.0f));  // faces down
    }
    // Fronts face the open interior: walls, floor, ceiling and light face the box centre; block
    // faces point away from their block's centre. Block triangles lie within x, z in the block
    // footprints below y = 0.34; the tall block's reach y = 0.33.
    const Vec3 box_centre(0.278f, 0.2744f, 0.2796f);
    const Vec3 short_centre(0.186f, 0.0825f, 0.1685f), tall_centre(0.3685f, 0.165f, 0.3515f);
    for (uint32_t tri = 0; tri < s.triangles.size(); ++tri) {
        bool block = true, tall = false;
        Vec3 centroid(0.0f);
        for (int k = 0; k < 3; ++k) {
            const Vec3 p = s.positions[s.triangles[tri][k]];
            centroid += p / 3.0f;
            block =
                block && p.x > 0.08f && p.x < 0.48f && p.z > 0.06f && p.z < 0.46f && p.y < 0.34f;
            tall = tall || p.y > 0.2f;
        }
        const Vec3 towards =
            !block ? box_centre - centroid : centroid - (tall ? tall_centre : short_centre);
        INFO("triangle " << tri);
        REQUIRE(glm::dot(s.triangle_cross(tri), towards) > 0.0f);
        const Material& m = s.materials[s.triangle_material[tri]];
        REQUIRE(m.metallic == 0.0f);
        REQUIRE(m.roughness == 1.0f);
    }
}

// ---------------------------------------------------------------------------------------------
// Hostile containers

TEST_CASE("loader: a GLB truncated anywhere is refused", "[loader][hostile]") {
    const std::vector<uint8_t> glb = one_triangle().glb_bytes();
    REQUIRE(load_bytes(glb).stats.triangles == 1);
    for (size_t k = 0; k < glb.size(); k += 4) {
        INFO("truncated to " << k << " bytes");
        std::vector<uint8_t> cut(glb.begin(), glb.begin() + long(k));
        REQUIRE_THROWS_AS(load_bytes(cut), InvalidScene);
        if (k >= 12) {
            // Also with the header's length made to agree, so the chunk checks are reached.
            put_u32(cut, 8, uint32_t(k));
            REQUIRE_THROWS_AS(load_bytes(cut), InvalidScene);
        }
    }
}

TEST_CASE("loader: bad GLB headers and chunk lengths are named", "[loader][hostile]") {
    TempDir dir;
    const std::vector<uint8_t> glb = one_triangle().glb_bytes();
    std::vector<uint8_t> b = glb;
    b[3] = 'X';
    REQUIRE_THROWS_WITH(load_bytes(b), Contains("magic"));
    write_file(dir / "bad.glb", b);
    REQUIRE_THROWS_WITH(load_gltf_file(dir / "bad.glb"), Contains("glb: bad magic"));

    b = glb;
    put_u32(b, 4, 1);
    REQUIRE_THROWS_WITH(load_bytes(b), Contains("glb: version 1 is not 2"));

    b = glb;
    put_u32(b, 8, 4096);
    REQUIRE_THROWS_WITH(load_bytes(b), Contains("glb: header length 4096 past the end of the " +
                                                std::to_string(glb.size()) + "-byte file"));

    b = glb;
    put_u32(b, 12, 0xfffffffcu);
    REQUIRE_THROWS_WITH(load_bytes(b), Contains("JSON chunk length 4294967292 past the end"));

    b = glb;
    const size_t bin_at = 20 + (size_t(b[12]) | size_t(b[13]) << 8 | size_t(b[14]) << 16);
    put_u32(b, bin_at, 0xfffffff0u);
    REQUIRE_THROWS_WITH(load_bytes(b), Contains("BIN chunk length 4294967280 past the end"));

    b = glb;
    put_u32(b, bin_at + 4, 0x12345678u);
    REQUIRE_THROWS_WITH(load_bytes(b), Contains("second chunk is not BIN"));

    REQUIRE_THROWS_WITH(load_text("not json at all"), Contains("neither a GLB"));
    REQUIRE_THROWS_AS(load_text("{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [ {"),
                      InvalidScene);
    REQUIRE_THROWS_WITH(load_text("{\"asset\": {\"version\": \"1.0\"}}"),
                        Contains("asset.version"));
    REQUIRE_THROWS_AS(load_bytes({}), InvalidScene);
}

// ---------------------------------------------------------------------------------------------
// Hostile accessors, buffers and values

TEST_CASE("loader: accessors and bufferViews are bounds-checked", "[loader][hostile]") {
    SECTION("accessor byteOffset past its bufferView") {
        GltfWriter w = one_triangle();
        w.doc["accessors"][1]["byteOffset"] = 12;
        REQUIRE_THROWS_WITH(
            load_text(w.gltf_text()),
            Contains("accessors[1]: reads 12 bytes past the end of bufferViews[1]"));
    }
    SECTION("count so large that offsets overflow 64 bits") {
        GltfWriter w = one_triangle();
        w.doc["accessors"][2]["count"] = uint64_t(1) << 62;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("accessors[2]") && Contains("past the end of bufferViews[2]"));
    }
    SECTION("bufferView past its buffer") {
        GltfWriter w = one_triangle();
        w.doc["bufferViews"][0]["byteOffset"] = 60;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("bufferViews[0]") && Contains("past the end of buffers[0]"));
    }
    SECTION("bufferView naming a missing buffer") {
        GltfWriter w = one_triangle();
        w.doc["bufferViews"][1]["buffer"] = 3;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("bufferViews[1]: buffer 3 past"));
    }
    SECTION("stride smaller than the element") {
        GltfWriter w = one_triangle();
        w.doc["bufferViews"][0]["byteStride"] = 8;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("accessors[0]: byteStride 8 of bufferViews[0] is smaller than "
                                     "the 12-byte element"));
    }
    SECTION("stride running the last element past the view") {
        GltfWriter w = one_triangle();
        w.doc["bufferViews"][0]["byteStride"] = 16;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("accessors[0]: reads 8 bytes past the end of bufferViews[0]"));
    }
    SECTION("component type that glTF 2.0 does not have") {
        GltfWriter w = one_triangle();
        w.doc["accessors"][2]["componentType"] = 5124;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("accessors[2]: componentType 5124"));
    }
    SECTION("normalized float") {
        GltfWriter w = one_triangle();
        w.doc["accessors"][0]["normalized"] = true;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("accessors[0]: normalized"));
    }
    SECTION("attribute naming a missing accessor") {
        GltfWriter w = one_triangle();
        w.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 9;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("meshes[0].primitives[0].attributes.NORMAL: accessor 9 past"));
    }
    SECTION("NORMAL count differing from POSITION") {
        GltfWriter w = one_triangle();
        w.doc["accessors"][1]["count"] = 2;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("differs from POSITION's 3"));
    }
}

TEST_CASE("loader: bad values are refused", "[loader][hostile]") {
    SECTION("NaN vertex") {
        GltfWriter w;
        const float nan = std::numeric_limits<float>::quiet_NaN();
        int mesh = w.add_mesh({P3{0, 0, 0}, P3{nan, 0, 0}, P3{0, 1, 0}}, {});
        w.add_scene({w.add("nodes", {{"mesh", mesh}})});
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("accessors[0]: element 1 of POSITION is NaN or Inf"));
    }
    SECTION("Inf uv") {
        GltfWriter w;
        const float inf = std::numeric_limits<float>::infinity();
        int mesh = w.add_mesh({P3{0, 0, 0}, P3{1, 0, 0}, P3{0, 1, 0}}, {}, -1, {},
                              {P2{0, 0}, P2{0, inf}, P2{0, 0}});
        w.add_scene({w.add("nodes", {{"mesh", mesh}})});
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("TEXCOORD_0 is NaN or Inf"));
    }
    SECTION("index past the vertices") {
        GltfWriter w;
        int mesh = w.add_mesh({P3{0, 0, 0}, P3{1, 0, 0}, P3{0, 1, 0}}, {0, 1, 9001});
        w.add_scene({w.add("nodes", {{"mesh", mesh}})});
        REQUIRE_THROWS_WITH(
            load_text(w.gltf_text()),
            Contains("meshes[0].primitives[0].indices: index 9001 past 3 vertices"));
    }
    SECTION("material factor overflowing float") {
        GltfWriter w = one_triangle();
        w.add("materials", {{"pbrMetallicRoughness", {{"baseColorFactor", {1e39, 1, 1, 1}}}}});
        w.doc["meshes"][0]["primitives"][0]["material"] = 0;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("materials[0]"));
    }
    SECTION("roughness out of range") {
        GltfWriter w = one_triangle();
        w.add("materials", {{"pbrMetallicRoughness", {{"roughnessFactor", 3.0}}}});
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("materials[0].pbrMetallicRoughness.roughnessFactor"));
    }
    SECTION("material index past the materials") {
        GltfWriter w = one_triangle();
        w.doc["meshes"][0]["primitives"][0]["material"] = 4;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("meshes[0].primitives[0].material: material 4 past"));
    }
    SECTION("unsupported required extension") {
        GltfWriter w = one_triangle();
        w.doc["extensionsUsed"] = {"KHR_lights_punctual", "KHR_draco_mesh_compression"};
        w.doc["extensionsRequired"] = {"KHR_lights_punctual", "KHR_draco_mesh_compression"};
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("extensionsRequired[1]") &&
                                                          Contains("KHR_draco_mesh_compression"));
    }
}

TEST_CASE("loader: absurd counts and sizes are refused against LoadLimits", "[loader][hostile]") {
    SECTION("zero-filled accessor with a huge count") {
        GltfWriter w = one_triangle();
        w.doc["accessors"][0].erase("bufferView");
        w.doc["accessors"][0]["count"] = 1000000000000ull;
        w.doc["meshes"][0]["primitives"][0].erase("indices");
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("accessors[0]: count 1000000000000 over the limit"));
    }
    SECTION("triangles after instancing") {
        GltfWriter w = one_triangle();
        std::vector<int> roots;
        for (int i = 0; i < 11; ++i) roots.push_back(w.add("nodes", {{"mesh", 0}}));
        w.doc["scenes"][0]["nodes"] = roots;
        LoadLimits limits;
        limits.max_triangles = 10;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text(), limits),
                            Contains("more than 10 triangles after instancing"));
    }
    SECTION("texture pixels") {
        LoadLimits limits;
        limits.max_texture_pixels = 3;
        REQUIRE_THROWS_WITH(load_text(textured_box(false).gltf_text(), limits),
                            Contains("images[0]") && Contains("over the limit of 3 pixels"));
    }
    SECTION("file bytes") {
        LoadLimits limits;
        limits.max_file_bytes = 100;
        REQUIRE_THROWS_WITH(load_bytes(one_triangle().glb_bytes(), limits),
                            Contains("over the limit"));
    }
    SECTION("image bufferView past its buffer") {
        GltfWriter w = textured_box(false);
        w.doc["bufferViews"][0]["byteLength"] = 100000;
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()),
                            Contains("bufferViews[0]") && Contains("past the end of buffers[0]"));
    }
    SECTION("image that is not PNG or JPEG") {
        GltfWriter w = textured_box(false);
        w.bin[0] = 'B';
        w.bin[1] = 'M';
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("images[0]: image is neither PNG"));
        GltfWriter webp = textured_box(false);
        webp.doc["images"][0] = {{"uri", "data:image/webp;base64,UklGRg=="}};
        REQUIRE_THROWS_WITH(load_text(webp.gltf_text()), Contains("images[0]"));
    }
}

TEST_CASE("loader: node hierarchies must be finite trees", "[loader][hostile]") {
    SECTION("cycle") {
        GltfWriter w = one_triangle();
        w.add("nodes", {{"children", {2}}});
        w.add("nodes", {{"children", {1}}});
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("cycle"));
    }
    SECTION("self child") {
        GltfWriter w = one_triangle();
        w.doc["nodes"][0]["children"] = {0};
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("nodes[0].children"));
    }
    SECTION("two parents") {
        GltfWriter w = one_triangle();
        w.add("nodes", {{"children", {0}}});
        w.add("nodes", {{"children", {0}}});
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("already has parent"));
    }
    SECTION("too deep") {
        GltfWriter w = one_triangle();
        for (int i = 1; i <= 300; ++i) w.add("nodes", {{"children", {i - 1}}});
        w.doc["scenes"][0]["nodes"] = {300};
        REQUIRE_THROWS_WITH(load_text(w.gltf_text()), Contains("deeper than 256 levels"));
    }
    SECTION("JSON nested without bound") {
        GltfWriter w = one_triangle();
        std::string text = w.gltf_text();
        text.insert(text.size() - 1,
                    ", \"extras\": " + std::string(100000, '[') + std::string(100000, ']'));
        REQUIRE_THROWS_WITH(load_text(text), Contains("nested deeper than"));
    }
}

// ---------------------------------------------------------------------------------------------
// External files stay inside the scene folder

TEST_CASE("loader: external URIs resolve only inside the scene folder", "[loader][hostile]") {
    TempDir dir;
    fs::create_directories(dir.path / "scene");
    GltfWriter w = one_triangle();
    // The refused targets hold valid data: had any of them been read, the load would succeed.
    write_file(dir / "secret.bin", w.bin);
    write_file(dir / "scene/ok.bin", w.bin);
    fs::create_symlink(dir.path / "secret.bin", dir.path / "scene/link.bin");
    auto load_with_uri = [&](const std::string& uri) {
        GltfWriter v = w;
        v.doc["buffers"][0]["uri"] = uri;
        v.write_gltf(dir / "scene/scene.gltf");
        return load_gltf_file(dir / "scene/scene.gltf");
    };
    REQUIRE(load_with_uri("ok.bin").stats.triangles == 1);
    REQUIRE(load_with_uri("./ok.bin").stats.triangles == 1);
    REQUIRE_THROWS_WITH(load_with_uri("../secret.bin"),
                        Contains("buffers[0]") && Contains("`..` components are refused"));
    REQUIRE_THROWS_WITH(load_with_uri("sub/../../secret.bin"), Contains("`..`"));
    REQUIRE_THROWS_WITH(load_with_uri(dir / "secret.bin"),
                        Contains("buffers[0]") && Contains("absolute paths are refused"));
    REQUIRE_THROWS_WITH(load_with_uri("%2e%2e/secret.bin"), Contains("`..`"));
    REQUIRE_THROWS_WITH(load_with_uri("%252e%252e/secret.bin"), Contains("after percent-decoding"));
    REQUIRE_THROWS_WITH(load_with_uri("file://" + (dir / "secret.bin")), Contains("schemes"));
    REQUIRE_THROWS_WITH(load_with_uri("http://example.com/secret.bin"), Contains("schemes"));
    REQUIRE_THROWS_WITH(load_with_uri("link.bin"), Contains("outside the scene folder"));
    REQUIRE_THROWS_WITH(load_with_uri("missing.bin"), Contains("buffers[0]"));

    // Images too.
    GltfWriter t = textured_box(true);
    write_file(dir / "secret.png", test_png());
    t.doc["images"][0] = {{"uri", "../secret.png"}};
    t.write_gltf(dir / "scene/tex.gltf");
    REQUIRE_THROWS_WITH(load_gltf_file(dir / "scene/tex.gltf"),
                        Contains("images[0]") && Contains("`..`"));

    // From memory no external file is opened at all, not even one in the working directory.
    GltfWriter m = w;
    m.doc["buffers"][0]["uri"] = "ok.bin";
    REQUIRE_THROWS_WITH(load_text(m.gltf_text()),
                        Contains("buffers[0]") && Contains("loading from memory"));
}

TEST_CASE("loader: a property of the wrong JSON type is refused, naming its path",
          "[loader][hostile]") {
    // tinygltf 2.7 reads a wrongly typed optional property as absent; each of these rendered as a
    // different scene before (metallic 1, a non-indexed triangle, no emission...).
    auto base = [] {
        GltfWriter w = one_triangle();
        w.add("materials",
              {{"pbrMetallicRoughness", {{"metallicFactor", 0.0}}}, {"emissiveFactor", {0, 0, 0}}});
        w.doc["meshes"][0]["primitives"][0]["material"] = 0;
        w.add("cameras",
              {{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.1}}}});
        return w;
    };
    const std::vector<std::tuple<std::string, Json, std::string, std::string>> cases = {
        {"/materials/0/pbrMetallicRoughness/metallicFactor", "x",
         "materials[0].pbrMetallicRoughness.metallicFactor", "expected a number"},
        {"/meshes/0/primitives/0/indices", "3", "meshes[0].primitives[0].indices",
         "expected a non-negative integer"},
        {"/meshes/0/primitives/0/indices", 2.5, "meshes[0].primitives[0].indices",
         "expected a non-negative integer"},
        {"/meshes/0/primitives/0/attributes/POSITION", "0",
         "meshes[0].primitives[0].attributes.POSITION", "expected a non-negative integer"},
        {"/materials/0/emissiveFactor", Json::array({"x", 1, 1}), "materials[0].emissiveFactor",
         "expected an array of numbers"},
        {"/materials/0/doubleSided", "yes", "materials[0].doubleSided", "expected true or false"},
        {"/materials/0/pbrMetallicRoughness", 1, "materials[0].pbrMetallicRoughness",
         "expected an object"},
        {"/accessors/0/byteOffset", -4, "accessors[0].byteOffset",
         "expected a non-negative integer"},
        {"/accessors/0/normalized", 1, "accessors[0].normalized", "expected true or false"},
        {"/bufferViews/0/byteLength", -1, "bufferViews[0].byteLength",
         "expected a non-negative integer"},
        {"/nodes/0/translation", Json::array({0, "1", 0}), "nodes[0].translation",
         "expected an array of numbers"},
        {"/nodes/0/mesh", Json(nullptr), "nodes[0].mesh", "expected a non-negative integer"},
        {"/scenes/0/nodes", Json::array({-1}), "scenes[0].nodes",
         "expected an array of non-negative integers"},
        {"/scene", "0", "scene", "expected a non-negative integer"},
        {"/cameras/0/perspective/yfov", "wide", "cameras[0].perspective.yfov", "expected a number"},
        {"/materials", Json::object(), "materials", "expected an array"},
        {"/materials/0", 7, "materials[0]", "expected an object"},
    };
    int checked = 0;
    for (const auto& [pointer, value, where, message] : cases) {
        GltfWriter w = base();
        w.doc[Json::json_pointer(pointer)] = value;
        for (bool glb : {false, true}) {
            INFO(pointer << " = " << value.dump() << (glb ? " (GLB)" : " (.gltf)"));
            try {
                if (glb)
                    load_bytes(w.glb_bytes());
                else
                    load_text(w.gltf_text());
                FAIL("accepted");
            } catch (const InvalidScene& e) {
                CHECK(e.where() == where);
                CHECK(e.message() == message);
                ++checked;
            }
        }
    }
    REQUIRE(checked == int(cases.size()) * 2);
    // The same properties with their right types load, and unknown or extension properties of
    // any type are left alone.
    GltfWriter ok = base();
    ok.doc["extras"] = {{"metallicFactor", "x"}};
    ok.doc["materials"][0]["extensions"] = {{"EXT_unknown", {{"indices", "3"}}}};
    REQUIRE(load_text(ok.gltf_text()).triangles.size() == 1);
    REQUIRE(load_bytes(ok.glb_bytes()).triangles.size() == 1);
}
