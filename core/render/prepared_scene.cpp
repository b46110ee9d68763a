#include "render/prepared_scene.h"

#include "util/timer.h"

namespace pbgi {

PreparedScene::PreparedScene(Scene scene) : scene_(std::move(scene)) {
    Timer t;
    tracer_ = std::make_unique<RayTracer>(scene_);
    lights_ = std::make_unique<DirectLighting>(scene_, *tracer_);
    build_ms_ = t.ms();
}

}  // namespace pbgi
