#include "microbuffer/microbuffer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <mutex>

#include "math/spherical_polygon.h"

namespace pbgi {
namespace {

std::unique_ptr<MicrobufferLayout> make_layout(int res) {
    auto L = std::make_unique<MicrobufferLayout>();
    L->res = res;
    L->pixel_count = 5 * res * res;
    const int n = L->pixel_count;
    const int s = MicrobufferLayout::kSubsamples;
    L->direction.resize(n);
    L->solid_angle.resize(n);
    L->cos_weight.resize(n);
    L->schlick_weight.resize(n);
    L->radius.resize(n);
    L->subsamples.resize(size_t(n) * s * s);
    const double step = 2.0 / res;
    for (int f = 0; f < 5; ++f) {
        for (int j = 0; j < res; ++j) {
            for (int i = 0; i < res; ++i) {
                const int px = (f * res + j) * res + i;
                double u0 = -1.0 + i * step, u1 = u0 + step;
                double v0 = -1.0 + j * step, v1 = v0 + step;
                L->direction[px] = glm::normalize(
                    microbuffer_face_point(f, float(0.5 * (u0 + u1)), float(0.5 * (v0 + v1))));
                // Every face is congruent to the z = 1 plane, so the +z formula serves all.
                L->solid_angle[px] = float(rectangle_solid_angle(u0, v0, u1, v1));
                Vec3 corners[4] = {microbuffer_face_point(f, float(u0), float(v0)),
                                   microbuffer_face_point(f, float(u1), float(v0)),
                                   microbuffer_face_point(f, float(u1), float(v1)),
                                   microbuffer_face_point(f, float(u0), float(v1))};
                L->cos_weight[px] = polygon_irradiance(Vec3(0.0f), Vec3(0, 0, 1), corners, 4);
                L->radius[px] = std::sqrt(L->solid_angle[px] / kPi);
                // (1 - cos)^5 cos over the pixel: the cos-weighted midpoint mean of (1 - cos)^5
                // (each midpoint's solid angle as 1 / |p|^3) times the exact cos_weight.
                const int q = MicrobufferLayout::kSchlickSubsamples;
                double cos_sum = 0.0, schlick_sum = 0.0;
                for (int b = 0; b < q; ++b)
                    for (int a = 0; a < q; ++a) {
                        const Vec3 d = microbuffer_face_point(f, float(u0 + (a + 0.5) * step / q),
                                                              float(v0 + (b + 0.5) * step / q));
                        const double len = glm::length(glm::dvec3(d));
                        const double c = double(d.z) / len;
                        if (c <= 0.0) continue;
                        const double w = c / (len * len * len);
                        cos_sum += w;
                        schlick_sum += w * std::pow(1.0 - c, 5.0);
                    }
                L->schlick_weight[px] =
                    cos_sum > 0.0 ? float(double(L->cos_weight[px]) * schlick_sum / cos_sum) : 0.0f;
                for (int b = 0; b < s; ++b)
                    for (int a = 0; a < s; ++a)
                        L->subsamples[size_t(px) * s * s + size_t(b * s + a)] = glm::normalize(
                            microbuffer_face_point(f, float(u0 + (a + 0.5) * step / s),
                                                   float(v0 + (b + 0.5) * step / s)));
            }
        }
    }
    L->max_radius = *std::max_element(L->radius.begin(), L->radius.end());
    L->subsample_reach.resize(size_t(n));
    for (int px = 0; px < n; ++px) {
        float r = 0.0f;
        for (int k = 0; k < s * s; ++k)
            r = std::max(r, glm::length(L->subsamples[size_t(px) * s * s + size_t(k)] -
                                        L->direction[size_t(px)]));
        L->subsample_reach[size_t(px)] = r;
    }
    L->ring.resize(size_t(5 * (res + 2) * (res + 2)));
    for (int f = 0; f < 5; ++f)
        for (int j = -1; j <= res; ++j)
            for (int i = -1; i <= res; ++i)
                L->ring[size_t((f * (res + 2) + j + 1) * (res + 2) + i + 1)] =
                    (unsigned(i) < unsigned(res) && unsigned(j) < unsigned(res))
                        ? (f * res + j) * res + i
                        : L->neighbor_across(f, i, j);
    return L;
}

}  // namespace

const MicrobufferLayout& MicrobufferLayout::get(int res) {
    static std::mutex mutex;
    static std::array<std::unique_ptr<MicrobufferLayout>, 129> cache;
    res = std::clamp(res, 1, 128);
    std::lock_guard<std::mutex> lock(mutex);
    if (!cache[size_t(res)]) cache[size_t(res)] = make_layout(res);
    return *cache[size_t(res)];
}

bool MicrobufferLayout::face_coords(const Vec3& d, int& face, float& u, float& v) const {
    const float ax = std::abs(d.x), ay = std::abs(d.y), az = d.z;
    if (az >= ax && az >= ay && az > 0.0f) {
        face = 0;
        u = d.x / az;
        v = d.y / az;
    } else if (ax >= ay) {
        if (!(ax > 0.0f) || -d.z > ax) return false;
        face = d.x > 0 ? 1 : 2;
        u = d.y / ax;
        v = d.z / ax;
    } else {
        if (!(ay > 0.0f) || -d.z > ay) return false;
        face = d.y > 0 ? 3 : 4;
        u = d.x / ay;
        v = d.z / ay;
    }
    return true;
}

int MicrobufferLayout::neighbor_across(int face, int i, int j) const {
    // Past the face's edge: the pixel on the adjacent face that the extended direction reaches.
    const float step = 2.0f / float(res);
    const Vec3 d = microbuffer_face_point(face, -1.0f + (float(i) + 0.5f) * step,
                                          -1.0f + (float(j) + 0.5f) * step);
    const int px = pixel_of(glm::normalize(d));
    if (px >= 0) return px;
    return (face * res + std::clamp(j, 0, res - 1)) * res + std::clamp(i, 0, res - 1);
}

int MicrobufferLayout::pixel_of(const Vec3& d) const {
    int face;
    float u, v;
    if (!face_coords(d, face, u, v)) return -1;
    int i = std::clamp(int((u + 1.0f) * 0.5f * float(res)), 0, res - 1);
    int j = std::clamp(int((v + 1.0f) * 0.5f * float(res)), 0, res - 1);
    return (face * res + j) * res + i;
}

Microbuffer::Microbuffer(int res) : layout_(&MicrobufferLayout::get(res)) {
    pixels_.resize(size_t(layout_->pixel_count));
    clear();
}

void Microbuffer::clear() {
    const Layer empty{INFINITY, -INFINITY, 0.0f, 0.0f, Color(0.0f)};
    std::fill(pixels_.begin(), pixels_.end(),
              Pixel{INFINITY, empty, empty, 0.0f, 0.0f, Color(0.0f), Vec3(0.0f), 0.0f});
}

void Microbuffer::fill(const Color& radiance) {
    const Layer empty{INFINITY, -INFINITY, 0.0f, 0.0f, Color(0.0f)};
    std::fill(pixels_.begin(), pixels_.end(),
              Pixel{1.0f, Layer{1.0f, 1.0f, 1.0f, 1.0f, radiance}, empty, 0.0f, 0.0f, Color(0.0f),
                    Vec3(0.0f), 0.0f});
}

bool Microbuffer::interior(int px) const {
    const MicrobufferLayout& L = *layout_;
    const Pixel& pixel = pixels_[size_t(px)];
    const Layer& p = pixel.near;
    // Whether the surface behind this one differs enough in radiance that hiding it matters: a
    // silhouette between like radiances (a closed box's creases and receding walls, which look
    // the same) keeps the fill, which loses no energy there.
    constexpr float kSilhouetteSlack = 4.0f * SplatDepth::kSameSurface;
    bool contrast = false;
    if (pixel.second.cover > 0.0f) {
        const float a = luminance(p.mean()), b = luminance(pixel.second.mean());
        contrast = std::max(a, b) > MicrobufferLayout::kSilhouetteContrast * std::min(a, b);
    }
    // A speck of a contrasting surface (a dark cluster's footprint, under half the pixel) is no
    // surface with a hole: filling the pixel with it hid the lit wall behind indirect's panel.
    if (contrast && p.cover < MicrobufferLayout::kSolidCoverage) return false;
    const int r2 = L.res * L.res;
    const int face = px / r2, j = (px / L.res) % L.res, i = px % L.res;
    const int around[4][2] = {{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}};
    for (const auto& ij : around) {
        const int n = L.neighbor(face, ij[0], ij[1]);
        // Neighbours wholly below the horizon hold nothing by construction; they don't count.
        if (L.cos_weight[size_t(n)] <= 0.0f) continue;
        const Layer& q = pixels_[size_t(n)].near;
        if (q.cover < MicrobufferLayout::kSolidCoverage) return false;
        // A neighbour whose nearest surface lies behind this one sees past its edge: the gap is
        // a silhouette, not a hole. Filling it with a sunlit box's side lit the shadowed floor
        // past its edge (and a dark side hid the sun patch): sun_room's worst block 37% at preview.
        if (contrast && glm::dot(pixel.plane_n, pixel.plane_n) > 0.0f) {
            // Behind the near surface's own plane, extended along the neighbour's direction (a
            // receding plane's next pixel is deeper but on that plane); a neighbour past the
            // plane's horizon sees something else whatever its depth.
            const float den = glm::dot(pixel.plane_n, L.direction[size_t(n)]);
            const float expected = den * pixel.plane_d > 0.0f ? pixel.plane_d / den : 0.0f;
            if (q.first > expected * (1.0f + kSilhouetteSlack)) return false;
        }
    }
    return true;
}

bool Microbuffer::enclosed(int px) const {
    const MicrobufferLayout& L = *layout_;
    const int r2 = L.res * L.res;
    const int face = px / r2, j = (px / L.res) % L.res, i = px % L.res;
    const int around[4][2] = {{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}};
    for (const auto& ij : around) {
        const int n = L.neighbor(face, ij[0], ij[1]);
        if (L.cos_weight[size_t(n)] <= 0.0f) continue;
        const Pixel& q = pixels_[size_t(n)];
        if (q.near.cover + q.second.cover + q.back_cover < MicrobufferLayout::kSolidCoverage)
            return false;
    }
    return true;
}

float Microbuffer::coverage(int px) const {
    const Pixel& p = pixels_[size_t(px)];
    if (p.near.cover >= 1.0f || (p.near.cover > 0.0f && interior(px))) return 1.0f;
    if (p.second.cover >= MicrobufferLayout::kSolidCoverage * (1.0f - p.near.cover)) return 1.0f;
    const float total = p.near.cover + p.second.cover + p.back_cover;
    if (total >= MicrobufferLayout::kSolidCoverage && enclosed(px)) return 1.0f;
    return std::min(1.0f, total);
}

Color Microbuffer::resolve(int px) const {
    const Pixel& p = pixels_[size_t(px)];
    if (p.near.cover == 0.0f) return Color(0.0f);
    // Overfull, or a hole inside a surface that covers the pixels around: all surface.
    if (p.near.cover >= 1.0f || interior(px)) return p.near.mean();
    // A silhouette or crease: a surface behind that covers most of the gap fills all of it.
    const float gap = 1.0f - p.near.cover;
    if (p.second.cover >= MicrobufferLayout::kSolidCoverage * gap)
        return p.near.radiance + gap * p.second.mean();
    // Mostly covered among covered pixels (a crease's neighbour, whose light spilled into the
    // crease pixel behind its near wall): the gap is a hole, filled by the pixel's own mix.
    // Requiring the neighbours' near surfaces alone lost 0.3% per gather in a closed box.
    const float total = p.near.cover + p.second.cover + p.back_cover;
    const Color sum = p.near.radiance + p.second.radiance + p.back_radiance;
    const float weight = p.near.weight + p.second.weight + p.back_weight;
    if (total < 1.0f && total >= MicrobufferLayout::kSolidCoverage && enclosed(px))
        return weight > 0.0f ? sum / weight : Color(0.0f);
    return sum;
}

void Microbuffer::composite(int px, float fraction, const Color& radiance, float depth,
                            float tolerance, float cos_ratio, const Vec3& plane_n, float plane_d) {
    Pixel& p = pixels_[size_t(px)];
    if (p.near.cover == 0.0f) {
        p.plane_n = plane_n;
        p.plane_d = plane_d;
    }
    for (Layer* layer : {&p.near, &p.second}) {
        if (layer->cover == 0.0f || depth <= layer->far) {
            if (p.near.cover == 0.0f) p.near_depth = depth;
            layer->first = std::min(layer->first, depth);
            layer->far = std::max(layer->far, depth + tolerance);
            layer->cover += fraction;
            layer->weight += fraction * cos_ratio;
            layer->radiance += fraction * cos_ratio * radiance;
            return;
        }
    }
    // A third surface shows only through the gaps the nearer two left.
    float add = std::min(fraction, 1.0f - p.near.cover - p.second.cover - p.back_cover);
    if (add <= 0.0f) return;
    p.back_cover += add;
    p.back_weight += add * cos_ratio;
    p.back_radiance += add * cos_ratio * radiance;
}

void Microbuffer::settle() {
    const MicrobufferLayout& L = *layout_;
    const int r2 = L.res * L.res;
    for (int px = 0; px < L.pixel_count; ++px) {
        if (L.cos_weight[size_t(px)] <= 0.0f) continue;
        Pixel& p = pixels_[size_t(px)];
        if (p.near.cover == 0.0f) continue;
        const int face = px / r2, j = (px / L.res) % L.res, i = px % L.res;
        const int around[4][2] = {{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}};
        // What shows of each layer: the near one up to full, the second up to the near one's
        // gap (resolve fills a gap from the second layer whatever it holds beyond it).
        const float gap = std::max(0.0f, 1.0f - p.near.cover);
        const float excess[2] = {p.near.cover - 1.0f, p.second.cover - gap};
        Layer* layers[2] = {&p.near, &p.second};
        for (int l = 0; l < 2; ++l) {
            Layer& from = *layers[l];
            if (!(excess[l] > 1e-6f)) continue;
            int to[4];
            float want[4], total = 0.0f;
            for (int k = 0; k < 4; ++k) {
                to[k] = L.neighbor(face, around[k][0], around[k][1]);
                want[k] = 0.0f;
                if (to[k] == px || L.cos_weight[size_t(to[k])] <= 0.0f) continue;
                const Layer& n = pixels_[size_t(to[k])].near;
                if (n.cover == 0.0f || n.cover >= 1.0f) continue;
                // The same surface: depth ranges that overlap.
                if (n.first > from.far || from.first > n.far) continue;
                want[k] = 1.0f - n.cover;
                // Over a contrasting surface behind, at most the neighbour's own coverage: the
                // excess is filter spill only where the surface goes on. Coplanar surfaces stacked
                // in one layer (indirect's panel 1 mm over its box's top) are overfull for real,
                // and their excess, moved into the speck of them a neighbour holds, hid the lit
                // wall behind it.
                const Layer& behind = pixels_[size_t(to[k])].second;
                if (behind.cover > 0.0f) {
                    const float a = luminance(from.mean()), b = luminance(behind.mean());
                    if (std::max(a, b) > MicrobufferLayout::kSilhouetteContrast * std::min(a, b))
                        want[k] = std::min(want[k], n.cover);
                }
                total += want[k];
            }
            if (!(total > 0.0f)) continue;
            const float moved = std::min(excess[l], total);
            const Color mean = from.radiance / from.cover;
            const float mean_weight = from.weight / from.cover;
            for (int k = 0; k < 4; ++k) {
                if (want[k] <= 0.0f) continue;
                const float m = moved * want[k] / total;
                Layer& n = pixels_[size_t(to[k])].near;
                n.cover += m;
                n.weight += m * mean_weight;
                n.radiance += m * mean;
            }
            from.cover -= moved;
            from.weight -= moved * mean_weight;
            from.radiance -= moved * mean;
        }
    }
}

void Microbuffer::splat_solid_angle(const Vec3& dir, float solid_angle, const Color& radiance,
                                    const SplatDepth& where) {
    if (!(solid_angle > 0.0f)) return;
    const MicrobufferLayout& L = *layout_;
    int face;
    float u, v;
    if (!L.face_coords(dir, face, u, v)) return;
    const float fx = (u + 1.0f) * 0.5f * float(L.res) - 0.5f;
    const float fy = (v + 1.0f) * 0.5f * float(L.res) - 0.5f;
    const int ci = std::clamp(int(std::floor(fx + 0.5f)), 0, L.res - 1);
    const int cj = std::clamp(int(std::floor(fy + 0.5f)), 0, L.res - 1);
    const int center = (face * L.res + cj) * L.res + ci;
    // Chord radius of a spherical cap of this solid angle: 2 sin(theta / 2) = sqrt(omega / pi).
    // Chords stand in for angles below, avoiding trigonometry; renormalisation keeps it exact.
    const float chord = std::sqrt(solid_angle * kInvPi);
    // The plane a planar element lies in (the depths SplatDepth::at gives), for interior().
    const Vec3 plane_n = where.planar ? where.normal : Vec3(0.0f);
    const float plane_d = where.planar ? glm::dot(where.normal, where.point) : 0.0f;
    if (chord <= MicrobufferLayout::kBilinearMaxChord * L.radius[size_t(center)]) {
        // Sub-pixel splat: bilinear weights over the four nearest pixel centres of its face, so
        // coverage varies smoothly and a surface of many small splats has no holes.
        const int i0 = int(std::floor(fx)), j0 = int(std::floor(fy));
        const float tx = fx - float(i0), ty = fy - float(j0);
        int taps[4];
        float weights[4], sum = 0.0f;
        for (int b = 0; b < 2; ++b) {
            for (int a = 0; a < 2; ++a) {
                const int t = 2 * b + a;
                taps[t] = L.neighbor(face, i0 + a, j0 + b);
                weights[t] = (a ? tx : 1.0f - tx) * (b ? ty : 1.0f - ty);
                // A planar element is seen only along directions that meet its plane's front:
                // a tap whose pixel lies behind the plane (its centre over half a pixel radius
                // past edge-on) would spill coverage onto whatever lies beyond the element's
                // silhouette (a crease's other wall), where it is clamped away. Pixels the plane
                // cuts through keep their tap (at res 1 a face is half in front).
                if (where.planar && glm::dot(where.normal, L.direction[size_t(taps[t])]) >
                                        MicrobufferLayout::kEdgeOnClip * L.radius[size_t(taps[t])])
                    weights[t] = 0.0f;
                // A pixel wholly below the horizon receives nothing: a tap there would drop its
                // share of the splat (the receiver's walls meet the floor along the horizon).
                if (L.cos_weight[size_t(taps[t])] <= 0.0f) weights[t] = 0.0f;
                sum += weights[t];
            }
        }
        if (!(sum > 0.0f)) {
            for (int b = 0; b < 2; ++b)
                for (int a = 0; a < 2; ++a)
                    weights[2 * b + a] = (a ? tx : 1.0f - tx) * (b ? ty : 1.0f - ty);
            sum = 1.0f;
        }
        for (int t = 0; t < 4; ++t) {
            if (weights[t] <= 0.0f) continue;
            const int px = taps[t];
            const float depth = where.at(L.direction[size_t(px)]);
            composite(px, weights[t] / sum * solid_angle / L.solid_angle[size_t(px)], radiance,
                      depth, where.tolerance(depth), L.cos_ratio(px, dir), plane_n, plane_d);
        }
        return;
    }
    // Anti-aliased cap footprint over the candidate pixels, renormalised to the exact solid angle
    // so the splat carries the right energy whatever the resolution.
    const float reach = chord + 2.0f * L.max_radius;
    thread_local std::vector<std::pair<int, float>> touched;
    touched.clear();
    double total = 0.0;
    auto consider = [&](int px) {
        if (L.cos_weight[size_t(px)] <= 0.0f) return;  // below the horizon: as the taps above
        const float d2 = 2.0f * std::max(0.0f, 1.0f - glm::dot(L.direction[size_t(px)], dir));
        if (d2 >= reach * reach) return;
        const float w = 2.0f * L.radius[size_t(px)];
        const float cover = std::clamp((chord - std::sqrt(d2)) / w + 0.5f, 0.0f, 1.0f);
        if (cover <= 0.0f) return;
        touched.emplace_back(px, cover);
        total += double(cover) * double(L.solid_angle[size_t(px)]);
    };
    if (reach > 0.5f) {
        for (int px = 0; px < L.pixel_count; ++px) consider(px);
    } else {
        // On every face within 90 degrees of dir, a window around dir's central projection onto
        // that face's plane; face coordinates stretch by at most 1 + u^2 + v^2 per radian. A face
        // farther than 90 degrees lies over 35 degrees (> reach) from dir.
        const float axis_dot[5] = {dir.z, dir.x, -dir.x, dir.y, -dir.y};
        for (int f = 0; f < 5; ++f) {
            const float da = axis_dot[f];
            if (da <= 0.0f) continue;
            const float fu = (f == 0 ? dir.x : f <= 2 ? dir.y : dir.x) / da;
            const float fv = (f == 0 ? dir.y : dir.z) / da;
            const float stretch = 1.0f + fu * fu + fv * fv;
            const float half = reach * stretch * 0.5f * float(L.res) + 1.0f;
            const float pi_ = (fu + 1.0f) * 0.5f * float(L.res) - 0.5f;
            const float pj = (fv + 1.0f) * 0.5f * float(L.res) - 0.5f;
            const int i_lo = std::max(0, int(std::floor(std::max(pi_ - half, -1.0f))));
            const int i_hi =
                std::min(L.res - 1, int(std::ceil(std::min(pi_ + half, float(L.res)))));
            const int j_lo = std::max(0, int(std::floor(std::max(pj - half, -1.0f))));
            const int j_hi = std::min(L.res - 1, int(std::ceil(std::min(pj + half, float(L.res)))));
            for (int j = j_lo; j <= j_hi; ++j)
                for (int i = i_lo; i <= i_hi; ++i) consider((f * L.res + j) * L.res + i);
        }
    }
    if (!(total > 0.0)) {
        const float depth = where.at(L.direction[size_t(center)]);
        composite(center, solid_angle / L.solid_angle[size_t(center)], radiance, depth,
                  where.tolerance(depth), L.cos_ratio(center, dir), plane_n, plane_d);
        return;
    }
    const float scale = float(double(solid_angle) / total);
    for (const auto& [px, cover] : touched) {
        const float depth = where.at(L.direction[size_t(px)]);
        composite(px, cover * scale, radiance, depth, where.tolerance(depth), L.cos_ratio(px, dir),
                  plane_n, plane_d);
    }
}

void Microbuffer::splat_triangle(const Vec3& a, const Vec3& b, const Vec3& c,
                                 const Color& radiance) {
    const MicrobufferLayout& L = *layout_;
    const Vec3 centroid = (a + b + c) / 3.0f;
    const float dist = glm::length(centroid);
    const float radius = std::max(glm::length(a - centroid),
                                  std::max(glm::length(b - centroid), glm::length(c - centroid)));
    if (!(dist > 0.0f)) return;
    const Vec3 dir = centroid / dist;
    const float bound = dist > radius ? std::asin(std::min(1.0f, radius / dist)) : kPi;
    const float reach = std::cos(std::min(kPi, bound + 1.5f * L.max_radius));
    const int s2 = MicrobufferLayout::kSubsamples * MicrobufferLayout::kSubsamples;
    // With the receiver at the origin a direction meets the triangle exactly when it lies on
    // the inner side of the three planes through the origin and an edge (and then at t > 0):
    // three dot products per subsample instead of a ray-triangle test.
    const Vec3 cr = glm::cross(b - a, c - a);
    const float cl = glm::length(cr);
    if (!(cl > 0.0f)) return;
    const Vec3 plane_n = cr / cl;
    const float plane_d = glm::dot(plane_n, a);
    const float side = plane_d < 0.0f ? -1.0f : 1.0f;  // the sign of det(a, b, c)
    const Vec3 nab = side * glm::cross(a, b), nbc = side * glm::cross(b, c),
               nca = side * glm::cross(c, a);
    // The same planes normalised: a pixel whose centre lies farther inside (outside) every
    // (some) plane than its subsamples reach from it is hit by all (none) of them, so only
    // pixels on the triangle's edges test their subsamples. The margin covers rounding.
    const float lab = glm::length(nab), lbc = glm::length(nbc), lca = glm::length(nca);
    const bool classify = lab > 0.0f && lbc > 0.0f && lca > 0.0f;
    const Vec3 mab = classify ? nab / lab : Vec3(0.0f), mbc = classify ? nbc / lbc : Vec3(0.0f),
               mca = classify ? nca / lca : Vec3(0.0f);
    constexpr float kMargin = 1e-4f;
    const uint32_t all_mask = (1u << s2) - 1u;
    struct TriangleHit {
        int px;
        float fraction, depth;
    };
    thread_local std::vector<TriangleHit> hit;
    hit.clear();
    double deposited = 0.0;
    for (int px = 0; px < L.pixel_count; ++px) {
        if (L.cos_weight[size_t(px)] <= 0.0f) continue;
        const Vec3& centre = L.direction[size_t(px)];
        if (glm::dot(centre, dir) < reach) continue;
        int hits = 0;
        uint32_t hit_mask = 0;
        const Vec3* sub = &L.subsamples[size_t(px) * size_t(s2)];
        bool tested = false;
        if (classify) {
            const float r = L.subsample_reach[size_t(px)] + kMargin;
            const float dab = glm::dot(centre, mab), dbc = glm::dot(centre, mbc),
                        dca = glm::dot(centre, mca);
            if (dab < -r || dbc < -r || dca < -r) continue;
            if (dab > r && dbc > r && dca > r) {
                hits = s2;
                hit_mask = all_mask;
                tested = true;
            }
        }
        if (!tested) {
            for (int k = 0; k < s2; ++k) {
                const Vec3& d = sub[k];
                if (glm::dot(d, nab) >= 0.0f && glm::dot(d, nbc) >= 0.0f &&
                    glm::dot(d, nca) >= 0.0f) {
                    ++hits;
                    hit_mask |= 1u << k;
                }
            }
        }
        if (!hits) continue;
        // Depth as planar splats give it (the plane's along the pixel's centre direction), so a
        // near-field triangle and the disks of the same surface form one layer even where the
        // surface recedes by more than the tolerance across the pixel.
        float depth = INFINITY;
        const float den = glm::dot(plane_n, L.direction[size_t(px)]);
        if (std::abs(den) > 1e-3f && plane_d / den > 0.0f) {
            depth = plane_d / den;
        } else {
            for (int k = 0; k < s2; ++k)
                if (hit_mask >> k & 1u) {
                    const float t = plane_d / glm::dot(plane_n, sub[k]);
                    if (t > 0.0f) depth = std::min(depth, t);
                }
            if (!(depth < INFINITY)) depth = dist;
        }
        hit.push_back({px, float(hits) / float(s2), depth});
        deposited += double(hits) / double(s2) * double(L.cos_weight[size_t(px)]);
    }
    // kSubsamples^2 equal-weight subsamples quantise the footprint, and a pixel's cosine varies
    // across it (most near the horizon, where the near walls meet the receiver's plane): at res 4
    // near-field triangles deposited 14% less than they send. Scale the coverage so the triangle
    // delivers its exact irradiance (the clipped polygon integral), as splats keep their solid
    // angle; a pixel the triangle fills stays full either way.
    const Vec3 tri[3] = {a, b, c};
    const double exact = double(polygon_irradiance(Vec3(0.0f), Vec3(0, 0, 1), tri, 3));
    if (!(exact > 0.0)) return;
    if (hit.empty()) {
        // Between subsamples: the pixel of its centroid takes all of it.
        const int px = L.pixel_of(dir);
        if (px < 0 || L.cos_weight[size_t(px)] <= 0.0f) return;
        composite(px, float(exact / double(L.cos_weight[size_t(px)])), radiance, dist,
                  SplatDepth::kSameSurface * dist, 1.0f, plane_n, plane_d);
        return;
    }
    const float scale = float(exact / deposited);
    for (const TriangleHit& h : hit)
        composite(h.px, h.fraction * scale, radiance, h.depth, SplatDepth::kSameSurface * h.depth,
                  1.0f, plane_n, plane_d);
}

Color Microbuffer::schlick_moment() const {
    const MicrobufferLayout& L = *layout_;
    glm::dvec3 e(0.0);
    for (int px = 0; px < L.pixel_count; ++px)
        if (L.schlick_weight[size_t(px)] > 0.0f)
            e += double(L.schlick_weight[size_t(px)]) * glm::dvec3(resolve(px));
    return Color(e);
}

Color Microbuffer::irradiance() const {
    const MicrobufferLayout& L = *layout_;
    glm::dvec3 e(0.0);
    for (int px = 0; px < L.pixel_count; ++px)
        e += double(L.cos_weight[size_t(px)]) * glm::dvec3(resolve(px));
    return Color(e);
}

}  // namespace pbgi
