#include "render/render_metadata.h"

#include <cmath>

namespace pbgi {

Mat4 world_to_camera(const Camera& camera) {
    // The same basis CameraRays builds: right = forward x up, up re-orthogonalised.
    const Vec3 f = glm::normalize(camera.forward);
    const Vec3 r = glm::normalize(glm::cross(f, camera.up));
    const Vec3 u = glm::cross(r, f);
    Mat4 m(1.0f);  // rows r, u, f; column 3 moves the camera to the origin
    for (int c = 0; c < 3; ++c) {
        m[c][0] = r[c];
        m[c][1] = u[c];
        m[c][2] = f[c];
    }
    m[3][0] = -glm::dot(r, camera.position);
    m[3][1] = -glm::dot(u, camera.position);
    m[3][2] = -glm::dot(f, camera.position);
    return m;
}

Mat4 world_to_ndc(const Camera& camera, int width, int height) {
    const float aspect = float(width) / float(height);
    Mat4 p(0.0f);  // camera space (x right, y up, z forward) to homogeneous NDC
    if (camera.orthographic) {
        const float xmag = camera.ymag * aspect;
        p[0][0] = 0.5f / xmag;
        p[1][1] = -0.5f / camera.ymag;
        p[3][0] = 0.5f;
        p[3][1] = 0.5f;
        p[2][2] = 1.0f;
        p[3][3] = 1.0f;
    } else {
        const float t = std::tan(0.5f * camera.yfov);
        p[0][0] = 0.5f / (t * aspect);
        p[1][1] = -0.5f / t;
        p[2][0] = 0.5f;  // x / z and y / z shifted by half the image after the divide
        p[2][1] = 0.5f;
        p[3][2] = 1.0f;  // z / w = 1 / depth keeps the matrix invertible
        p[2][3] = 1.0f;  // w = z
    }
    return p * world_to_camera(camera);
}

ImageMetadata render_metadata(const RenderJob& job, double render_seconds) {
    ImageMetadata m;
    m.has_camera = true;
    m.world_to_camera = world_to_camera(job.camera);
    m.world_to_ndc = world_to_ndc(job.camera, job.width, job.height);
    m.samples_per_pixel = job.settings.spp;
    m.render_time_seconds = render_seconds;
    return m;
}

}  // namespace pbgi
