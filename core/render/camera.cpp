#include "render/camera.h"

#include <cmath>
#include <string>

#include "util/error.h"

namespace pbgi {

CameraRays::CameraRays(const Camera& camera, int width, int height)
    : cam_(camera), width_(width), height_(height) {
    right_ = glm::normalize(glm::cross(cam_.forward, cam_.up));
    cam_.up = glm::cross(right_, cam_.forward);
    tan_half_y_ = std::tan(0.5f * cam_.yfov);
    aspect_ = float(width) / float(height);
}

Ray CameraRays::generate(float x, float y) const {
    // Film coordinates in [-1, 1], y up.
    float sx = 2.0f * x / float(width_) - 1.0f;
    float sy = 1.0f - 2.0f * y / float(height_);
    Ray r;
    if (cam_.orthographic) {
        float xmag = cam_.ymag * aspect_;
        r.origin = cam_.position + right_ * (sx * xmag) + cam_.up * (sy * cam_.ymag);
        r.direction = cam_.forward;
    } else {
        r.origin = cam_.position;
        r.direction = glm::normalize(cam_.forward + right_ * (sx * tan_half_y_ * aspect_) +
                                     cam_.up * (sy * tan_half_y_));
    }
    return r;
}

float CameraRays::footprint(float distance) const {
    if (cam_.orthographic) return 2.0f * cam_.ymag / float(height_);
    return 2.0f * tan_half_y_ * distance / float(height_);
}

Camera default_camera(const Bounds3& bounds) {
    Camera c;
    c.name = "default";
    c.yfov = 45.0f * kPi / 180.0f;
    Vec3 center = bounds.empty() ? Vec3(0) : bounds.center();
    float radius = bounds.empty() ? 1.0f : std::max(0.5f * bounds.diagonal(), 1e-20f);
    float dist = 1.1f * radius / std::sin(0.5f * c.yfov);
    c.position = center + Vec3(0, 0, dist);
    c.forward = Vec3(0, 0, -1);
    c.up = Vec3(0, 1, 0);
    return c;
}

Camera select_camera(const Scene& scene, int index) {
    if (index < 0) return scene.cameras.empty() ? default_camera(scene.bounds) : scene.cameras[0];
    if (size_t(index) >= scene.cameras.size())
        throw InvalidSettings("camera", "camera " + std::to_string(index) +
                                            " out of range: the scene has " +
                                            std::to_string(scene.cameras.size()) + " cameras");
    return scene.cameras[size_t(index)];
}

}  // namespace pbgi
