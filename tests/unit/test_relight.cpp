// The two-stage bake (geometry, then lighting): relighting a cached geometry with another scene's
// lights and emission equals a full bake of that scene bit for bit; the canonical digests split a
// scene into exactly those halves; the bake reports rising progress.
#include <catch2/catch.hpp>
#include <cstring>
#include <mutex>

#include "render/bake.h"
#include "scene/scene_digest.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

// Emitter over a receiver with a plate between, a textured emitter, and a point light, so every
// lighting path of the bake (sampled or surfel area lights, punctual light, bounces) is used.
Scene lit_squares(float le, float intensity) {
    Scene scene = parallel_squares(1.0f, 0.5f, 0.7f, le, true);
    Texture tex;
    tex.width = tex.height = 2;
    tex.texels = {Vec4(1.0f), Vec4(0.5f, 1.0f, 0.25f, 1.0f), Vec4(0.2f), Vec4(1.0f, 0.0f, 1.0f, 1)};
    scene.textures.push_back(tex);
    for (Material& m : scene.materials)
        if (m.emits()) m.emissive_texture = 0;
    PunctualLight light;
    light.position = Vec3(0.3f, -0.2f, 0.2f);
    light.intensity = Color(intensity, 0.5f * intensity, 0.25f * intensity);
    scene.lights.push_back(light);
    return scene;
}

std::string bytes_of(void (*write)(const Scene&, const ByteSink&), const Scene& scene) {
    std::string out;
    write(scene, [&](const void* p, size_t n) { out.append(static_cast<const char*>(p), n); });
    return out;
}

template <typename T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    // memcmp must not see the null data() of an empty vector.
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

bool same_vec3(const Vec3& a, const Vec3& b) { return std::memcmp(&a, &b, sizeof(Vec3)) == 0; }

// Every array of the cloud and every field of the tree, by bit pattern.
void require_identical(const BakedCloud& a, const BakedCloud& b) {
    REQUIRE(same_bits(a.cloud.positions, b.cloud.positions));
    REQUIRE(same_bits(a.cloud.normals, b.cloud.normals));
    REQUIRE(same_bits(a.cloud.areas, b.cloud.areas));
    REQUIRE(same_bits(a.cloud.albedo, b.cloud.albedo));
    REQUIRE(same_bits(a.cloud.emission, b.cloud.emission));
    REQUIRE(same_bits(a.cloud.reflected, b.cloud.reflected));
    REQUIRE(same_bits(a.cloud.triangle, b.cloud.triangle));
    REQUIRE(same_bits(a.cloud.edge1, b.cloud.edge1));
    REQUIRE(same_bits(a.cloud.edge2, b.cloud.edge2));
    REQUIRE(a.octree.nodes.size() == b.octree.nodes.size());
    for (size_t k = 0; k < a.octree.nodes.size(); ++k) {
        const OctreeNode &x = a.octree.nodes[k], &y = b.octree.nodes[k];
        REQUIRE(same_vec3(x.bounds.lo, y.bounds.lo));
        REQUIRE(same_vec3(x.bounds.hi, y.bounds.hi));
        REQUIRE(same_vec3(x.centroid, y.centroid));
        REQUIRE(same_vec3(x.normal, y.normal));
        REQUIRE((x.area == y.area && x.radius == y.radius && x.cone_cos == y.cone_cos));
        REQUIRE((x.begin == y.begin && x.end == y.end && x.first_child == y.first_child &&
                 x.child_count == y.child_count && x.model == y.model && x.sh_area == y.sh_area &&
                 x.sh_power == y.sh_power));
    }
    REQUIRE(same_bits(a.octree.power, b.octree.power));
    REQUIRE(same_bits(a.octree.sh_area, b.octree.sh_area));
    REQUIRE(same_bits(a.octree.sh_power, b.octree.sh_power));
    REQUIRE(a.octree.stats().bytes == b.octree.stats().bytes);
}

class RecordingProgress : public Progress {
  public:
    void fraction(double f) override {
        std::lock_guard<std::mutex> lock(mutex_);
        seen.push_back(f);
    }
    std::vector<double> seen;

  private:
    std::mutex mutex_;
};

}  // namespace

TEST_CASE("digests: geometry ignores lights and emission, lighting ignores geometry-only data",
          "[bake][digest]") {
    const Scene a = lit_squares(4.0f, 1.0f), b = lit_squares(2.0f, 3.0f);
    REQUIRE(bytes_of(write_geometry_bytes, a) == bytes_of(write_geometry_bytes, b));
    REQUIRE(bytes_of(write_lighting_bytes, a) != bytes_of(write_lighting_bytes, b));
    REQUIRE(bytes_of(write_lighting_bytes, a) == bytes_of(write_lighting_bytes, lit_squares(4, 1)));

    Scene moved = a;
    moved.positions[0].x += 1e-3f;
    REQUIRE(bytes_of(write_geometry_bytes, moved) != bytes_of(write_geometry_bytes, a));
    REQUIRE(bytes_of(write_lighting_bytes, moved) == bytes_of(write_lighting_bytes, a));
    Scene recoloured = a;
    recoloured.materials[0].base_color *= 0.5f;
    REQUIRE(bytes_of(write_geometry_bytes, recoloured) != bytes_of(write_geometry_bytes, a));
    Scene texture_edit = a;  // the emissive texture belongs to lighting
    texture_edit.textures[0].texels[1] = Vec4(0.0f);
    REQUIRE(bytes_of(write_geometry_bytes, texture_edit) == bytes_of(write_geometry_bytes, a));
    REQUIRE(bytes_of(write_lighting_bytes, texture_edit) != bytes_of(write_lighting_bytes, a));
}

TEST_CASE("relight: a cached geometry lit with other lights equals a full bake bit for bit",
          "[bake][relight]") {
    const PreparedScene first(lit_squares(4.0f, 1.0f)), second(lit_squares(2.0f, 3.0f));
    for (AreaLightMode mode : {AreaLightMode::Sampled, AreaLightMode::Surfels}) {
        for (int bounces : {1, 2}) {
            for (bool sh : {true, false}) {
                RenderSettings s;
                s.surfel_count = 3000;
                s.area_lights = mode;
                s.bounces = bounces;
                s.cluster_sh = sh;
                s.seed = 7;
                CAPTURE(int(mode), bounces, sh);
                auto geometry = bake_geometry(first, s);
                REQUIRE(geometry->cloud.size() > 3000);
                auto relit = light_point_cloud(second, *geometry, s);
                auto full = bake_point_cloud(second, s);
                require_identical(*relit, *full);
                // And it really is relit: the first scene's own cloud differs.
                auto original = light_point_cloud(first, *geometry, s);
                REQUIRE_FALSE(same_bits(original->cloud.reflected, full->cloud.reflected));
                // The geometry holds no lighting.
                for (const Color& e : geometry->cloud.emission) REQUIRE(e == Color(0.0f));
            }
        }
    }
}

TEST_CASE("bake progress: fractions rise from 0 to 1 through placement, direct and bounces",
          "[bake][progress]") {
    const PreparedScene scene(lit_squares(4.0f, 1.0f));
    RenderSettings s;
    s.surfel_count = 3000;
    s.bounces = 3;
    RecordingProgress progress;
    bake_point_cloud(scene, s, &progress);
    REQUIRE(progress.seen.size() > 10);
    REQUIRE(progress.seen.front() == 0.0);
    REQUIRE(progress.seen.back() == 1.0);
    // Reports between 0.15 (geometry done) and 0.45 (direct done) and in the bounces' share.
    int direct = 0, bounce = 0;
    for (double f : progress.seen) {
        REQUIRE((f >= 0.0 && f <= 1.0));
        direct += f > 0.15 && f < 0.45;
        bounce += f > 0.45 && f < 1.0;
    }
    REQUIRE(direct > 0);
    REQUIRE(bounce > 0);
}
