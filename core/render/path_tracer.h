#pragma once
/// The reference: a Monte Carlo path tracer on the same scene, materials, lights and units as
/// PBGI, with the same meaning of `bounces` (indirect bounces; 0 = direct only).
#include "render/renderer.h"

namespace pbgi {

/// Path-traces `job` (settings.spp samples per pixel). Deterministic for a given seed.
RenderResult render_path_traced(const PreparedScene& scene, const RenderJob& job,
                                Progress* progress);

}  // namespace pbgi
