#include "scene/scene_digest.h"

#include <cstdint>
#include <string>
#include <vector>

namespace pbgi {
namespace {

// Every field goes out in a fixed width and order, each array behind its length, so two scenes
// give the same bytes exactly when the fields are equal (floats compare by bit pattern).
struct Writer {
    const ByteSink& sink;
    void tag(const char* s) { bytes(s, std::char_traits<char>::length(s) + 1); }
    void bytes(const void* p, size_t n) {
        if (n) sink(p, n);
    }
    void u64(uint64_t v) { bytes(&v, sizeof v); }
    void i32(int32_t v) { bytes(&v, sizeof v); }
    void f32(float v) { bytes(&v, sizeof v); }
    void vec3(const Vec3& v) {
        f32(v.x);
        f32(v.y);
        f32(v.z);
    }
    template <typename T>
    void array(const std::vector<T>& v) {
        u64(v.size());
        bytes(v.data(), v.size() * sizeof(T));
    }
    void texture(const Scene& scene, int index) {
        i32(index);
        if (index < 0 || size_t(index) >= scene.textures.size()) return;
        const Texture& t = scene.textures[size_t(index)];
        i32(t.width);
        i32(t.height);
        i32(int32_t(t.wrap_s));
        i32(int32_t(t.wrap_t));
        array(t.texels);
    }
};

}  // namespace

void write_geometry_bytes(const Scene& scene, const ByteSink& sink) {
    Writer w{sink};
    w.tag("pbgi-geometry-1");
    w.array(scene.positions);
    w.array(scene.normals);
    w.array(scene.uvs);
    w.array(scene.triangles);
    w.array(scene.triangle_material);
    w.u64(scene.materials.size());
    for (const Material& m : scene.materials) {
        w.vec3(m.base_color);
        w.f32(m.metallic);
        w.f32(m.roughness);
        w.i32(m.double_sided ? 1 : 0);
        w.texture(scene, m.base_color_texture);
        w.texture(scene, m.metallic_roughness_texture);
    }
}

void write_lighting_bytes(const Scene& scene, const ByteSink& sink) {
    Writer w{sink};
    w.tag("pbgi-lighting-1");
    w.u64(scene.lights.size());
    for (const PunctualLight& l : scene.lights) {
        w.i32(int32_t(l.type));
        w.vec3(l.position);
        w.vec3(l.direction);
        w.vec3(l.intensity);
        w.f32(l.inner_cone);
        w.f32(l.outer_cone);
        w.f32(l.range);
    }
    w.u64(scene.materials.size());
    for (const Material& m : scene.materials) {
        w.vec3(m.emissive);
        // evaluate_material reads the emissive texture only for a material that emits.
        w.texture(scene, m.emits() ? m.emissive_texture : -1);
    }
}

}  // namespace pbgi
