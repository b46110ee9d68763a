#include "image_metadata.h"

#include "render/render_metadata.h"
#include "settings_json.h"

namespace pbgi {

void set_render_metadata(Image& image, const RenderJob& job, double render_seconds,
                         const std::string& scene_id, const std::string& version) {
    image.metadata = render_metadata(job, render_seconds);
    // "software" as OpenImageIO names it; the rest under a "pbgi." prefix, as Blender writes
    // "cycles.<layer>.samples".
    image.metadata.strings = {{"software", "pbgi " + version},
                              {"pbgi.settings", canonical_json(job.settings).dump()},
                              {"pbgi.sceneId", scene_id}};
}

}  // namespace pbgi
