#pragma once
/// Browser previews of a job's output, rendered by the daemon so the browser never decodes EXR:
/// one AOV layer of the EXR at an exposure, as an 8-bit sRGB PNG, and `pbgi compare`'s numbers
/// and false-colour difference image between two jobs.
#include <string>
#include <vector>

#include "util.h"

namespace pbgi::server {

/// The layers a preview can show, in the order the dashboard lists them.
const std::vector<std::string>& preview_layers();

/// Layers present in a pbgi EXR (`beauty` for R,G,B, then `direct`, `indirect` ...).
std::vector<std::string> exr_layers(const std::string& exr_path);

/// What a preview shows.
struct PreviewOptions {
    std::string aov = "beauty";  ///< one of preview_layers()
    double exposure = 0.0;       ///< stops, applied to radiance layers (beauty, direct, ...)
};

/// A PNG of one layer of the EXR at `exr_path`: radiance layers x 2^exposure then sRGB, exactly
/// as the job's own PNG is encoded (so beauty at exposure 0 equals it); albedo as stored; normal
/// as (n + 1) / 2; depth as grey, near white, background black. Throws ApiError 404 for a layer
/// the file lacks.
std::vector<unsigned char> preview_png(const std::string& exr_path, const PreviewOptions& options);

/// `pbgi compare`'s figures of image `a` against reference `b` (EXR or PNG files): pixel metrics,
/// 8x8 block metrics and fireflies. Throws ApiError 422 when the sizes differ.
Json compare_json(const std::string& a_path, const std::string& b_path);

/// The false-colour relative-error image of `a` against `b`, as a PNG.
std::vector<unsigned char> difference_png(const std::string& a_path, const std::string& b_path);

}  // namespace pbgi::server
