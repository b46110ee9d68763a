#include "render/screen_irradiance.h"

#include <algorithm>
#include <cmath>

namespace pbgi {
namespace {

// Same surface: normals within ~25 degrees, the sample close to the anchor's tangent plane, and
// no farther than the anchor spacing allows (in pixel footprints at the sample's distance).
constexpr float kMinNormalDot = 0.9f;
constexpr float kMaxPlaneOffset = 0.1f;  ///< x the distance between sample and anchor
constexpr float kMaxFootprints = 1.5f;   ///< x spacing, in pixel footprints
// The bilinear weight a level's usable anchors must hold, else the sample refines (coarse levels)
// or gathers itself (spacing 2). A partial cell extrapolates its anchors' irradiance towards the
// surface it lost them to, which is how contacts and creases darken: coarse levels must be almost
// whole (0.3 there left a 17.6% block at the Cornell short block's base; 0.8 gives 5.6% and
// relMSE 3.7e-4 -> 1.3e-4 at preview for 2.2x the anchors), while spacing 2 extrapolates at
// most a pixel or two.
constexpr float kCoarseMinWeight = 0.8f;
constexpr float kFineMinWeight = 0.3f;
// ... except where an anchor on the sample's own surface is there but farther than its radius
// allows: its gather saw the irradiance change within that distance, so the others would carry
// their light past the change (sun_room final: a wall's base beside a shadowed floor strip, 2 px
// of anchors from 0.27 to 0.014, interpolated 30% high). The finest level then gathers itself.
// sun_room final worst 8x8 block 11.9% -> 7.8%, relMSE -10%, for +15% CPU (docs/artifacts.md).
// A cell whose anchors' irradiance differs by more than this ratio is refined too: bilinear
// interpolation cannot follow the fall-off into a contact where the cache radius does not catch it
// (draft's tolerance 100). Worst 8x8 block of the Cornell draft 11.3% -> 8.7%, sun_room draft
// relMSE -26% (against each scene's `final`); 1.5 refined on the gathers' own noise in `indirect`
// and left patches (relMSE +19%) there. Preview and final already refine by radius: unchanged.
constexpr float kMaxAnchorContrast = 2.0f;
constexpr float kNeighbourReach = 0.25f;  ///< x reach, for the 8 neighbours' own gathers
// True when q (with normal nq) lies on the surface of (p, n) within `reach`.
bool same_surface(const Vec3& p, const Vec3& n, const Vec3& q, const Vec3& nq, float reach) {
    if (glm::dot(nq, n) < kMinNormalDot) return false;
    const Vec3 d = p - q;
    const float len = glm::length(d);
    return len <= reach && std::abs(glm::dot(nq, d)) <= kMaxPlaneOffset * len;
}

/// Ward's R_i: the harmonic mean distance of the surfaces a gather saw, cosine-weighted over its
/// microbuffer (empty pixels count as infinitely far). Irradiance changes on about this scale.
float harmonic_mean_distance(const Microbuffer& buffer) {
    const MicrobufferLayout& layout = buffer.layout();
    double weight = 0.0, inverse = 0.0;
    for (int i = 0; i < layout.pixel_count; ++i) {
        const double w = layout.cos_weight[size_t(i)];
        if (!(w > 0.0)) continue;
        weight += w;
        const float d = buffer.depth(i);
        if (std::isfinite(d) && d > 0.0f) inverse += w * double(buffer.coverage(i)) / double(d);
    }
    return inverse > 0.0 ? float(weight / inverse) : INFINITY;
}

}  // namespace

void ScreenIrradiance::begin_tile(int x0, int y0, int x1, int y1, int width, int height) {
    // A sample at film x in [x0, x1) interpolates anchors at multiples of the spacing from
    // floor((x - 0.5) / s) * s to one spacing further; finer levels stay inside that span.
    const int s = spacing_;
    if (width != width_ || height != height_) kept_.clear();
    width_ = width;
    height_ = height;
    rx0_ = std::max(0, int(std::floor((float(x0) - 0.5f) / float(s))) * s);
    ry0_ = std::max(0, int(std::floor((float(y0) - 0.5f) / float(s))) * s);
    const int rx1 = std::min(width - 1, (int(std::floor((float(x1) - 0.5f) / float(s))) + 1) * s);
    const int ry1 = std::min(height - 1, (int(std::floor((float(y1) - 0.5f) / float(s))) + 1) * s);
    rw_ = std::max(0, rx1 - rx0_ + 1);
    rh_ = std::max(0, ry1 - ry0_ + 1);
    anchors_.assign(size_t(rw_) * size_t(rh_), Anchor{});
    tx0_ = x0;
    ty0_ = y0;
    tw_ = std::max(0, x1 - x0);
    th_ = std::max(0, y1 - y0);
    own_.assign(size_t(tw_) * size_t(th_), PixelGathers{});
}

bool ScreenIrradiance::find_own(int x, int y, const Vec3& p, const Vec3& n, float reach,
                                Color& irradiance, Color* schlick) const {
    // Every same-surface gather within reach in the 3x3 pixels, weighted by inverse distance.
    const int ci = x - tx0_, cj = y - ty0_;
    float wsum = 0.0f;
    Color sum(0.0f), schlick_sum(0.0f);
    // A neighbour's gathers serve within a quarter of the pixel's own reach (3/8 of a footprint
    // at normal view): relMSE against Cycles, main -> this, 128x128, bounces 1: Cornell preview
    // 1.103e-4 -> 1.083e-4, draft 3.414e-4 -> 3.409e-4, final 3.72e-5 -> 3.46e-5; Cornell small
    // preview 1.242e-4 -> 1.053e-4; interior preview 2.3532e-4 -> 2.3546e-4 (the one rise: the
    // adaptive sampler's choices move with any change; at half the reach it was 2.3537e-4 but
    // draft rose on all three), draft and final lower; glossy preview 1.633e-3 -> 1.627e-3.
    for (int j = std::max(0, cj - 1); j <= std::min(th_ - 1, cj + 1); ++j)
        for (int i = std::max(0, ci - 1); i <= std::min(tw_ - 1, ci + 1); ++i)
            own_[size_t(j) * size_t(tw_) + size_t(i)].blend(
                p, n, i == ci && j == cj ? reach : kNeighbourReach * reach, wsum, sum, schlick_sum);
    if (!(wsum > 0.0f)) return false;
    irradiance = sum / wsum;
    if (schlick) *schlick = schlick_sum / wsum;
    return true;
}

void ScreenIrradiance::add_own(int x, int y, const Vec3& p, const Vec3& n, const Color& irradiance,
                               const Color& schlick) {
    const int i = x - tx0_, j = y - ty0_;
    if (i < 0 || j < 0 || i >= tw_ || j >= th_) return;
    own_[size_t(j) * size_t(tw_) + size_t(i)].add(p, n, irradiance, schlick);
}

const ScreenIrradiance::Anchor* ScreenIrradiance::anchor(int px, int py, const CameraRays& camera,
                                                         const RayTracer& tracer,
                                                         Gatherer& gatherer, GatherStats* stats,
                                                         AnchorStats* anchor_stats) {
    const int i = px - rx0_, j = py - ry0_;
    if (i < 0 || j < 0 || i >= rw_ || j >= rh_) return nullptr;
    Anchor& a = anchors_[size_t(j) * size_t(rw_) + size_t(i)];
    if (a.state == State::Unknown) {
        const uint64_t key = uint64_t(py) * uint64_t(width_) + uint64_t(px);
        if (const auto kept = kept_.find(key); kept != kept_.end()) {
            a = kept->second;
            return a.state == State::Valid ? &a : nullptr;
        }
        a.state = State::Missed;
        Ray ray = camera.generate(float(px) + 0.5f, float(py) + 0.5f);
        SurfaceHit hit;
        if (tracer.intersect(ray, hit)) {
            a.state = State::Valid;
            a.position = hit.position;
            a.normal = hit.shading_normal;
            a.irradiance = gatherer.irradiance(hit.position, hit.shading_normal, stats);
            a.schlick = gatherer.schlick_moment();
            a.valid_radius = tolerance_ * harmonic_mean_distance(gatherer.microbuffer());
            if (anchor_stats) ++anchor_stats->anchors;
        }
        kept_.emplace(key, a);
    }
    return a.state == State::Valid ? &a : nullptr;
}

bool ScreenIrradiance::lookup(Vec2 film, const Vec3& p, const Vec3& n, float distance,
                              const CameraRays& camera, const RayTracer& tracer, Gatherer& gatherer,
                              GatherStats* stats, AnchorStats* anchor_stats, Color& irradiance,
                              Color* schlick) {
    const float footprint = camera.footprint(distance);
    // Levels stop at spacing 2: pixel-centre anchors would extrapolate into creases from one
    // pixel away (+0.5% mean indirect in the Cornell box, measured); the pixel's own gather
    // serves there instead. (Stopping at 4 saved gathers while coarse levels took any cell of
    // weight 0.3, but with kCoarseMinWeight 0.8 it raised the Cornell preview's relMSE by 2.6%.)
    for (int s = spacing_; s >= 2; s /= 2) {
        const float gx = (film.x - 0.5f) / float(s), gy = (film.y - 0.5f) / float(s);
        const int i0 = int(std::floor(gx)), j0 = int(std::floor(gy));
        const float tx = gx - float(i0), ty = gy - float(j0);
        // Anchors are not widened for oblique views: interpolating over the longer world
        // distances there raised the Cornell box's relMSE by 11-15% (measured) for 1.7x fewer
        // gathers, and the mean indirect by 0.5% at spacing 2.
        const float reach = kMaxFootprints * float(s) * footprint;
        float weight = 0.0f, lo = INFINITY, hi = 0.0f;
        bool out_of_radius = false;  // a same-surface anchor whose radius excludes the sample
        Color sum(0.0f), schlick_sum(0.0f);
        for (int b = 0; b < 2; ++b) {
            for (int a = 0; a < 2; ++a) {
                const float w = (a ? tx : 1.0f - tx) * (b ? ty : 1.0f - ty);
                if (w <= 0.0f) continue;
                const Anchor* an = anchor((i0 + a) * s, (j0 + b) * s, camera, tracer, gatherer,
                                          stats, anchor_stats);
                if (!an || !same_surface(p, n, an->position, an->normal, reach)) continue;
                // Within the anchor's irradiance-cache radius only.
                if (glm::length(p - an->position) > an->valid_radius) {
                    out_of_radius = true;
                    continue;
                }
                weight += w;
                sum += w * an->irradiance;
                schlick_sum += w * an->schlick;
                const float y = luminance(an->irradiance);
                lo = std::min(lo, y);
                hi = std::max(hi, y);
            }
        }
        if (weight < (s > 2 ? kCoarseMinWeight : kFineMinWeight) || (s == 2 && out_of_radius) ||
            (s > 2 && hi > kMaxAnchorContrast * lo)) {
            if (anchor_stats) ++anchor_stats->refined;
            continue;
        }
        irradiance = sum / weight;
        if (schlick) *schlick = schlick_sum / weight;
        return true;
    }
    return false;
}

bool PixelGathers::find(const Vec3& p, const Vec3& n, float reach, Color& irradiance,
                        Color* schlick) const {
    for (int i = 0; i < count_; ++i) {
        const Entry& e = entries_[i];
        if (same_surface(p, n, e.position, e.normal, reach)) {
            irradiance = e.irradiance;
            if (schlick) *schlick = e.schlick;
            return true;
        }
    }
    return false;
}

void PixelGathers::blend(const Vec3& p, const Vec3& n, float reach, float& weight, Color& sum,
                         Color& schlick_sum) const {
    for (int i = 0; i < count_; ++i) {
        const Entry& e = entries_[i];
        if (!same_surface(p, n, e.position, e.normal, reach)) continue;
        const float w = 1.0f / std::max(glm::length(p - e.position), 1e-3f * reach);
        weight += w;
        sum += w * e.irradiance;
        schlick_sum += w * e.schlick;
    }
}

void PixelGathers::add(const Vec3& p, const Vec3& n, const Color& irradiance,
                       const Color& schlick) {
    Entry& e = entries_[count_ < kMax ? count_++ : next_++ % kMax];
    e = {p, n, irradiance, schlick};
}

}  // namespace pbgi
