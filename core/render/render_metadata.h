#pragma once
/// What a render knows about its image beyond the pixels (camera matrices, samples, time), for
/// the EXR header; the host adds its strings (software, settings, scene id).
#include "image/image.h"
#include "render/renderer.h"

namespace pbgi {

/// OpenEXR's worldToCamera of `camera`: x right, y up, z the viewing direction (left-handed).
Mat4 world_to_camera(const Camera& camera);

/// OpenEXR's worldToNDC of `camera` for a width x height image: after the divide by w, (0, 0)
/// is the image's top-left corner and (1, 1) its bottom-right, as CameraRays maps film
/// positions; z / w is 1 / depth (perspective) or the camera-space z (orthographic).
Mat4 world_to_ndc(const Camera& camera, int width, int height);

/// The camera matrices, the spp ceiling and the render time of `job`.
ImageMetadata render_metadata(const RenderJob& job, double render_seconds);

}  // namespace pbgi
