// Glossy receivers: the microbuffer's radiance convolved with the receiver's BRDF lobe instead of
// the cosine. Each pixel's weight is the integral of f(wo, w) cos over the pixel, as the exact
// clipped cosine integral (MicrobufferLayout::cos_weight) times the cosine-weighted mean of f
// over the pixel's kSubsamples^2 directions; a constant f gives exactly f x cos_weight, so a
// Lambertian lobe reproduces irradiance() x albedo / pi.
//
// Where microbuffer_res limits: a pixel spans about (pi / 2) / res radians, and its radiance is
// one value, so a lobe narrower than a pixel reflects a pixel-sized blur of what it sees. The
// renderer traces such smooth receivers' specular part instead (render/renderer.cpp).
#include <algorithm>
#include <cmath>

#include "gather/gather.h"

namespace pbgi {
namespace {

// Lobes narrower than this many microbuffer pixels (alpha x res below it) get kFineSubsamples^2
// directions in the pixels near their peak instead of the layout's kSubsamples^2: at res 8 and
// roughness 0.3 the 3 x 3 weights erred by -1.6% / +2.1% (normal / 60 degree view, furnace).
constexpr float kFineAlphaRes = 1.5f;
constexpr int kFineSubsamples = 6;

}  // namespace

Color Gatherer::reflected(const Vec3& p, const Vec3& n, const Vec3& wo, const Bsdf& bsdf,
                          GatherStats* stats, bool diffuse_only) {
    rasterize(p, n, stats);
    return convolve(Frame::from_normal(n).to_local(wo), bsdf, diffuse_only);
}

Color Gatherer::convolve(const Vec3& wo, const Bsdf& bsdf, bool diffuse_only) const {
    const MicrobufferLayout& L = buffer_.layout();
    constexpr int s2 = MicrobufferLayout::kSubsamples * MicrobufferLayout::kSubsamples;
    auto f = [&](const Vec3& wi) {
        return diffuse_only ? bsdf.eval_diffuse(wo, wi) : bsdf.eval(wo, wi);
    };
    // Pixels within a few lobe widths of the mirror direction, for narrow lobes.
    const bool fine =
        !bsdf.lambert_only() && !diffuse_only && bsdf.alpha() * float(L.res) < kFineAlphaRes;
    const Vec3 mirror(-wo.x, -wo.y, wo.z);
    const float near_cos = std::cos(std::min(kPi, 5.0f * bsdf.alpha() + 2.0f * L.max_radius));
    glm::dvec3 sum(0.0);
    for (int px = 0; px < L.pixel_count; ++px) {
        const float cw = L.cos_weight[size_t(px)];
        if (cw <= 0.0f) continue;
        const Color radiance = buffer_.radiance(px);
        if (!(max_component(radiance) > 0.0f)) continue;
        Color fc(0.0f);
        float cos_sum = 0.0f;
        if (fine && glm::dot(L.direction[size_t(px)], mirror) > near_cos) {
            const int r2 = L.res * L.res, face = px / r2;
            const int j = (px / L.res) % L.res, i = px % L.res;
            const float step = 2.0f / float(L.res);
            for (int b = 0; b < kFineSubsamples; ++b) {
                for (int a = 0; a < kFineSubsamples; ++a) {
                    const Vec3 d = glm::normalize(microbuffer_face_point(
                        face, -1.0f + (float(i) + (a + 0.5f) / kFineSubsamples) * step,
                        -1.0f + (float(j) + (b + 0.5f) / kFineSubsamples) * step));
                    if (d.z <= 0.0f) continue;
                    // Cosine x the subsample's solid angle (dA cos_face / r^2, as 1 / |p|^3).
                    const float m = std::max(std::abs(d.x), std::max(std::abs(d.y), std::abs(d.z)));
                    const float c = d.z * m * m * m;
                    fc += f(d) * c;
                    cos_sum += c;
                }
            }
        } else {
            const Vec3* sub = &L.subsamples[size_t(px) * size_t(s2)];
            for (int k = 0; k < s2; ++k) {
                const float c = sub[k].z;
                if (c <= 0.0f) continue;
                fc += f(sub[k]) * c;
                cos_sum += c;
            }
        }
        Color mean_f;
        if (cos_sum > 0.0f) {
            mean_f = fc / cos_sum;
        } else {
            // A horizon pixel whose subsamples all fall below: f just above the horizon.
            const Vec3 d = L.direction[size_t(px)];
            mean_f = f(glm::normalize(Vec3(d.x, d.y, std::max(d.z, 1e-3f))));
        }
        sum += double(cw) * glm::dvec3(mean_f * radiance);
    }
    return Color(sum);
}

}  // namespace pbgi
