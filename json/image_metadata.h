#pragma once
/// The EXR header of a render (the CLI's and the daemon's): core's camera matrices, spp and
/// render time (render/render_metadata.h), plus the software, the settings as JSON and the
/// scene id.
#include <string>

#include "render/renderer.h"

namespace pbgi {

/// Sets `image.metadata` for `job`, rendered in `render_seconds` from the scene whose SHA-256
/// (the daemon's scene id) is `scene_id`; `version` is pbgi's.
void set_render_metadata(Image& image, const RenderJob& job, double render_seconds,
                         const std::string& scene_id, const std::string& version);

}  // namespace pbgi
