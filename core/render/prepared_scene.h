#pragma once
/// A loaded scene with its acceleration structure and light data, built once and shared by every
/// render of that scene (the daemon keeps these per scene).
#include <memory>

#include "lighting/direct.h"
#include "lighting/light_set.h"
#include "raytrace/raytracer.h"
#include "scene/scene.h"

namespace pbgi {

/// Scene + Embree BVH + its lights (emitters and punctual lights, built once). Immutable after
/// construction; share it through shared_ptr across threads.
class PreparedScene {
  public:
    explicit PreparedScene(Scene scene);
    PreparedScene(const PreparedScene&) = delete;
    PreparedScene& operator=(const PreparedScene&) = delete;

    const Scene& scene() const { return scene_; }
    const RayTracer& tracer() const { return *tracer_; }
    /// The scene's emitters and punctual lights.
    const LightSet& light_set() const { return *light_set_; }
    /// Direct-light queries over light_set().
    const DirectLighting& lights() const { return *lights_; }
    double build_ms() const { return build_ms_; }

  private:
    Scene scene_;
    std::unique_ptr<RayTracer> tracer_;
    std::unique_ptr<LightSet> light_set_;
    std::unique_ptr<DirectLighting> lights_;
    double build_ms_ = 0.0;
};

}  // namespace pbgi
