#pragma once
/// A pixel's camera samples summed (beauty and the standard AOVs), and the image layers their
/// means go to. Shared by the PBGI renderer and the path tracer so both write the same outputs.
#include <cmath>
#include <cstddef>

#include "image/image.h"

namespace pbgi {

/// Sums of one pixel's samples, in double: a pixel may average thousands.
struct PixelSum {
    glm::dvec3 beauty{0.0}, emission{0.0}, direct{0.0}, indirect{0.0}, albedo{0.0}, normal{0.0};
    double depth = 0.0;  ///< summed over hits only
    int hits = 0;        ///< samples that hit a surface
    /// Adds one sample; beauty = emitted + direct + indirect. A sample that hit nothing may be
    /// added with an infinite depth (and zeros), or not at all: either way it lowers alpha.
    void add(const Color& emitted, const Color& direct_light, const Color& indirect_light,
             const Color& surface_albedo, const Vec3& surface_normal, float hit_depth) {
        beauty += glm::dvec3(emitted + direct_light + indirect_light);
        emission += glm::dvec3(emitted);
        direct += glm::dvec3(direct_light);
        indirect += glm::dvec3(indirect_light);
        albedo += glm::dvec3(surface_albedo);
        normal += glm::dvec3(surface_normal);
        if (!std::isfinite(hit_depth)) return;
        depth += double(hit_depth);
        ++hits;
    }
};

/// The beauty pixels and their alpha (the fraction of samples that hit a surface) plus, when
/// enabled, the direct, indirect, emission, albedo, normal and depth AOVs. Colours and albedo
/// and normal are means over all samples (premultiplied, like the beauty); depth is the mean
/// ray distance over the samples that hit, +inf where none did.
class PixelOutput {
  public:
    PixelOutput(Image& image, bool aovs);
    /// Writes the mean of `samples` samples to pixel index i.
    void store(size_t i, const PixelSum& sum, int samples);

  private:
    Image& image_;
    float* direct_ = nullptr;
    float* indirect_ = nullptr;
    float* emission_ = nullptr;
    float* albedo_ = nullptr;
    float* normal_ = nullptr;
    float* depth_ = nullptr;
};

}  // namespace pbgi
