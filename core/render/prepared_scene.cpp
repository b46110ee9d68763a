#include "render/prepared_scene.h"

#include "util/timer.h"

namespace pbgi {

PreparedScene::PreparedScene(Scene scene) : scene_(std::move(scene)) {
    Timer t;
    tracer_ = std::make_unique<RayTracer>(scene_);
    light_set_ = std::make_unique<LightSet>(scene_, *tracer_);
    lights_ = std::make_unique<DirectLighting>(*light_set_);
    build_ms_ = t.ms();
}

}  // namespace pbgi
