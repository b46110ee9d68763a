#include "math/vmf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "util/parallel.h"

namespace pbgi {

float vmf_density(float kappa, float cos_to_mean) {
    // Below ~1e-4 the series of kappa / (1 - e^{-2 kappa}) = 1/2 + kappa/2 + ... is exact to
    // float precision; expm1 keeps the denominator accurate in between.
    if (kappa < 1e-4f)
        return (0.5f + 0.5f * kappa) * std::exp(kappa * (cos_to_mean - 1.0f)) / (2.0f * kPi);
    // Past kappa = 9, 1 - e^{-2 kappa} is 1 to float precision: skip the expm1 in the hot path.
    const float norm =
        kappa > 9.0f ? kappa * (0.5f * kInvPi) : kappa / (2.0f * kPi * -std::expm1(-2.0f * kappa));
    return norm * std::exp(kappa * (std::min(cos_to_mean, 1.0f) - 1.0f));
}

float vmf_mean_resultant(float kappa) {
    // coth(k) - 1/k, with the series k/3 - k^3/45 near 0 where the difference cancels.
    if (kappa < 1e-2f) return kappa / 3.0f - kappa * kappa * kappa / 45.0f;
    if (kappa > 20.0f) return 1.0f - 1.0f / kappa;  // coth(k) = 1 to float precision
    const double k = double(kappa);
    return float(1.0 / std::tanh(k) - 1.0 / k);
}

float vmf_sharpness_from_resultant(float r) {
    r = std::clamp(r, 0.0f, 1.0f);
    const float den = 1.0f - r * r;
    if (!(den > 0.0f)) return kMaxVmfSharpness;
    return std::min(kMaxVmfSharpness, r * (3.0f - r * r) / den);
}

namespace {

// Weighted mean resultant vector of a lobe, whose length sum is what merging keeps.
Vec3 resultant(const VmfLobe& l) {
    return vmf_weight(l) * vmf_mean_resultant(l.sharpness) * l.mean;
}

}  // namespace

VmfLobe vmf_merge(const VmfLobe& a, const VmfLobe& b) {
    VmfLobe m;
    m.amplitude = a.amplitude + b.amplitude;
    const float wa = vmf_weight(a), wb = vmf_weight(b), w = wa + wb;
    if (!(w > 0.0f)) {
        m.mean = a.mean;
        m.sharpness = std::min(a.sharpness, b.sharpness);
        return m;
    }
    const Vec3 r = (resultant(a) + resultant(b)) / w;
    const float len = glm::length(r);
    m.mean = len > 1e-12f ? r / len : (wa >= wb ? a.mean : b.mean);
    m.sharpness = vmf_sharpness_from_resultant(len);
    return m;
}

float vmf_merge_cost(const VmfLobe& a, const VmfLobe& b) {
    const Vec3 ra = resultant(a), rb = resultant(b);
    const float sum = glm::length(ra) + glm::length(rb);
    if (!(sum > 0.0f)) return 0.0f;
    return std::max(0.0f, 1.0f - glm::length(ra + rb) / sum);
}

float vmf_reduce(std::vector<VmfLobe>& lobes, int max_lobes) {
    max_lobes = std::max(1, max_lobes);
    // Zero-weight lobes carry no light worth a slot, but their amplitude (a colour with zero
    // luminance, or rounding) is folded into the strongest lobe so no energy is dropped.
    Color dropped(0.0f);
    size_t kept = 0;
    for (size_t i = 0; i < lobes.size(); ++i) {
        if (vmf_weight(lobes[i]) > 0.0f)
            lobes[kept++] = lobes[i];
        else
            dropped += lobes[i].amplitude;
    }
    lobes.resize(kept);
    float worst = 0.0f;
    // The greedy scan is O(n^3): long lists (a 256-surfel leaf) are first reduced in chunks of
    // kChunk, in order, until the whole list fits one chunk.
    constexpr size_t kChunk = 24;
    while (lobes.size() > std::max(kChunk, size_t(max_lobes))) {
        std::vector<VmfLobe> next, chunk;
        for (size_t b = 0; b < lobes.size(); b += kChunk) {
            chunk.assign(lobes.begin() + std::ptrdiff_t(b),
                         lobes.begin() + std::ptrdiff_t(std::min(lobes.size(), b + kChunk)));
            worst = std::max(worst, vmf_reduce(chunk, max_lobes));
            next.insert(next.end(), chunk.begin(), chunk.end());
        }
        if (next.size() >= lobes.size()) break;  // max_lobes >= kChunk: nothing to gain
        lobes.swap(next);
    }
    // Resultant vectors and their lengths cached: the pair scan is O(n^2) per merge.
    std::vector<Vec3> res(lobes.size());
    std::vector<float> len(lobes.size());
    for (size_t i = 0; i < lobes.size(); ++i) {
        res[i] = resultant(lobes[i]);
        len[i] = glm::length(res[i]);
    }
    while (int(lobes.size()) > max_lobes) {
        size_t bi = 0, bj = 1;
        float best = std::numeric_limits<float>::infinity();
        for (size_t i = 0; i < lobes.size(); ++i) {
            for (size_t j = i + 1; j < lobes.size(); ++j) {
                const float sum = len[i] + len[j];
                const float c = sum > 0.0f ? 1.0f - glm::length(res[i] + res[j]) / sum : 0.0f;
                if (c < best) {
                    best = c;
                    bi = i;
                    bj = j;
                }
            }
        }
        lobes[bi] = vmf_merge(lobes[bi], lobes[bj]);
        res[bi] = resultant(lobes[bi]);
        len[bi] = glm::length(res[bi]);
        lobes.erase(lobes.begin() + std::ptrdiff_t(bj));
        res.erase(res.begin() + std::ptrdiff_t(bj));
        len.erase(len.begin() + std::ptrdiff_t(bj));
        worst = std::max(worst, std::max(0.0f, best));
    }
    if (!lobes.empty() && max_component(glm::abs(dropped)) > 0.0f) {
        size_t strongest = 0;
        for (size_t i = 1; i < lobes.size(); ++i)
            if (vmf_weight(lobes[i]) > vmf_weight(lobes[strongest])) strongest = i;
        lobes[strongest].amplitude += dropped;
    }
    return worst;
}

void vmf_add_sh(const VmfLobe& lobe, float c[3][9]) {
    const float k = lobe.sharpness;
    const float a1 = vmf_mean_resultant(k);
    // 1 - 3 A(k) / k -> k^2 / 15 as k -> 0.
    const float a2 = k < 1e-2f ? k * k / 15.0f : 1.0f - 3.0f * a1 / k;
    const Vec3& d = lobe.mean;
    const float y[9] = {0.282095f,
                        0.488603f * d.y * a1,
                        0.488603f * d.z * a1,
                        0.488603f * d.x * a1,
                        1.092548f * d.x * d.y * a2,
                        1.092548f * d.y * d.z * a2,
                        0.315392f * (3.0f * d.z * d.z - 1.0f) * a2,
                        1.092548f * d.x * d.z * a2,
                        0.546274f * (d.x * d.x - d.y * d.y) * a2};
    for (int ch = 0; ch < 3; ++ch)
        for (int j = 0; j < 9; ++j) c[ch][j] += lobe.amplitude[ch] * y[j];
}

namespace {

float ggx_d(float alpha, float cos_h) {
    const float a2 = alpha * alpha;
    const float t = cos_h * cos_h * (a2 - 1.0f) + 1.0f;
    return a2 / (kPi * t * t);
}

// Height-correlated Smith visibility G / (4 cos_i cos_o).
float ggx_v(float alpha, float ci, float co) {
    const float a2 = alpha * alpha;
    const float gv = ci * std::sqrt(co * co * (1.0f - a2) + a2);
    const float gl = co * std::sqrt(ci * ci * (1.0f - a2) + a2);
    const float s = gv + gl;
    return s > 0.0f ? 0.5f / s : 0.0f;
}

// Local directions with stratified (u, v) in the unit square: the GGX half vector
// (pdf D(h) cos_h), and the uniform hemisphere (pdf 1 / 2 pi).
Vec3 ggx_half_vector(float alpha, float u, float v) {
    const float tan2 = alpha * alpha * u / std::max(1e-12f, 1.0f - u);
    const float c = 1.0f / std::sqrt(1.0f + tan2), s = std::sqrt(std::max(0.0f, 1.0f - c * c));
    const float phi = 2.0f * kPi * v;
    return Vec3(s * std::cos(phi), s * std::sin(phi), c);
}
Vec3 uniform_hemisphere(float u, float v) {
    const float c = u, s = std::sqrt(std::max(0.0f, 1.0f - c * c)), phi = 2.0f * kPi * v;
    return Vec3(s * std::cos(phi), s * std::sin(phi), c);
}
Vec3 reflect_about(const Vec3& wi, const Vec3& h) { return 2.0f * glm::dot(wi, h) * h - wi; }

// One quadrature over the hemisphere of outgoing directions for light from wi: calls
// fn(wo, weight) with weights such that sum weight x g(wo) ~ int_H g dwo, by the balance
// heuristic over GGX half-vector samples and uniform samples (n x n each).
template <typename Fn>
void hemisphere_quadrature(float alpha, const Vec3& wi, int n, Fn&& fn) {
    const float inv_n2 = 1.0f / float(n * n);
    auto pdf_ggx = [&](const Vec3& wo) {
        Vec3 h = wi + wo;
        const float len = glm::length(h);
        if (!(len > 0.0f)) return 0.0f;
        h /= len;
        const float oh = glm::dot(wo, h);
        return oh > 0.0f ? ggx_d(alpha, h.z) * h.z / (4.0f * oh) : 0.0f;
    };
    const float pdf_uniform = 1.0f / (2.0f * kPi);
    for (int strategy = 0; strategy < 2; ++strategy) {
        for (int i = 0; i < n; ++i) {
            for (int j = 0; j < n; ++j) {
                const float u = (float(i) + 0.5f) / float(n), v = (float(j) + 0.5f) / float(n);
                const Vec3 wo = strategy == 0 ? reflect_about(wi, ggx_half_vector(alpha, u, v))
                                              : uniform_hemisphere(u, v);
                if (!(wo.z > 0.0f)) continue;
                const float p = pdf_ggx(wo) + pdf_uniform;
                fn(wo, inv_n2 / p);
            }
        }
    }
}

// Tabulated fit of the GGX reflection lobe, per (cos_i, roughness = sqrt(alpha)) node.
struct FitTable {
    static constexpr int kCos = kGgxFitCos, kRough = kGgxFitRough;
    static constexpr float kMinRough = 0.0316f;  // sqrt(kMinGgxAlpha)
    struct Entry {
        // int_H D V cos_i dwo, and with the Schlick weight (1 - wo.h)^5, each divided by the
        // fitted unit lobe's integral over the hemisphere (so amplitude x that = the exact energy).
        float t0, t5;
        float elevation;  // of the fitted mean, from the normal towards the mirror side
        float log_kappa;  // of the fitted sharpness
    };
    std::array<Entry, kCos * kRough> e{};

    static float cos_node(int i) { return std::max(0.02f, float(i) / float(kCos - 1)); }
    static float rough_node(int j) {
        return kMinRough + (1.0f - kMinRough) * float(j) / float(kRough - 1);
    }

    // The shipped table (math/vmf_fit_table.inc), flattened as t0, t5, elevation, log kappa.
    explicit FitTable(const float* data) {
        for (size_t k = 0; k < e.size(); ++k)
            e[k] = {data[4 * k], data[4 * k + 1], data[4 * k + 2], data[4 * k + 3]};
    }

    FitTable() {
        struct Sample {
            Vec3 wo;
            float w, f, f5;
        };
        // ~1 s on one core, so the table ships precomputed; entries are independent, written by
        // index.
        parallel_for(kCos * kRough, 8, [&](int64_t begin, int64_t end) {
            std::vector<Sample> samples;
            for (int64_t ij = begin; ij < end; ++ij) {
                const int i = int(ij / kRough), j = int(ij % kRough);
                const float ci = cos_node(i), si = std::sqrt(std::max(0.0f, 1.0f - ci * ci));
                const Vec3 wi(si, 0.0f, ci);
                {
                    const float r = rough_node(j), alpha = r * r;
                    samples.clear();
                    double t0 = 0, t5 = 0;
                    hemisphere_quadrature(alpha, wi, 24, [&](const Vec3& wo, float w) {
                        const Vec3 h = glm::normalize(wi + wo);
                        const float f = ggx_d(alpha, h.z) * ggx_v(alpha, ci, wo.z) * ci;
                        const float s = 1.0f - std::clamp(glm::dot(wo, h), 0.0f, 1.0f);
                        const float f5 = f * (s * s * s * s * s);
                        t0 += double(w) * f;
                        t5 += double(w) * f5;
                        samples.push_back({wo, w, f, f5});
                    });
                    // Least squares over the hemisphere for the lobe's shape (mean elevation and
                    // kappa), its scale fixed so that its integral over the hemisphere is exact:
                    // the GGX tail makes moment matching far too wide (measured relative L2 0.8 at
                    // roughness 0.2), and energy must be conserved for the bounce.
                    auto fraction = [&](float kappa, float elev) {
                        const Vec3 mu(-std::sin(elev), 0.0f, std::cos(elev));
                        double s = 0;
                        for (const Sample& q : samples)
                            s += double(q.w) * vmf_density(kappa, glm::dot(mu, q.wo));
                        return s;
                    };
                    // With scale s = t0 / sum(w v): error = s^2 sum(w v^2) - 2 s sum(w v f) +
                    // const.
                    auto error = [&](float log_kappa, float elev) {
                        const float kappa = std::exp(log_kappa);
                        const Vec3 mu(-std::sin(elev), 0.0f, std::cos(elev));
                        double sv = 0, svv = 0, svf = 0;
                        for (const Sample& q : samples) {
                            const double v = vmf_density(kappa, glm::dot(mu, q.wo));
                            sv += double(q.w) * v;
                            svv += double(q.w) * v * v;
                            svf += double(q.w) * v * double(q.f);
                        }
                        const double scale = sv > 0 ? t0 / sv : 0.0;
                        return scale * scale * svv - 2.0 * scale * svf;
                    };
                    auto golden = [](float lo, float hi, int iters, auto&& fn) {
                        const float g = 0.618034f;
                        float a = hi - g * (hi - lo), b = lo + g * (hi - lo);
                        double fa = fn(a), fb = fn(b);
                        for (int it = 0; it < iters; ++it) {
                            if (fa < fb) {
                                hi = b;
                                b = a;
                                fb = fa;
                                a = hi - g * (hi - lo);
                                fa = fn(a);
                            } else {
                                lo = a;
                                a = b;
                                fa = fb;
                                b = lo + g * (hi - lo);
                                fb = fn(b);
                            }
                        }
                        return 0.5f * (lo + hi);
                    };
                    float elev = std::acos(ci);
                    float lk = std::log(std::max(0.1f, 0.5f / (alpha * alpha)));
                    for (int pass = 0; pass < 2; ++pass) {
                        lk = golden(std::log(0.05f), std::log(kMaxVmfSharpness), 12,
                                    [&](float x) { return error(x, elev); });
                        elev = golden(std::max(0.0f, elev - 0.4f), std::min(1.5607f, elev + 0.4f),
                                      8, [&](float x) { return error(lk, x); });
                    }
                    const double frac = std::max(1e-6, fraction(std::exp(lk), elev));
                    Entry& en = e[size_t(i * kRough + j)];
                    en.t0 = float(t0 / frac);
                    en.t5 = float(t5 / frac);
                    en.elevation = elev;
                    en.log_kappa = lk;
                }
            }
        });
    }

    Entry lookup(float ci, float rough) const {
        const float x = std::clamp(ci, 0.0f, 1.0f) * float(kCos - 1);
        const float y =
            std::clamp((rough - kMinRough) / (1.0f - kMinRough), 0.0f, 1.0f) * float(kRough - 1);
        const int i0 = std::min(int(x), kCos - 2), j0 = std::min(int(y), kRough - 2);
        const float fx = x - float(i0), fy = y - float(j0);
        auto at = [&](int i, int j) { return e[size_t(i * kRough + j)]; };
        auto mix = [](const Entry& a, const Entry& b, float t) {
            return Entry{a.t0 + (b.t0 - a.t0) * t, a.t5 + (b.t5 - a.t5) * t,
                         a.elevation + (b.elevation - a.elevation) * t,
                         a.log_kappa + (b.log_kappa - a.log_kappa) * t};
        };
        Entry r = mix(mix(at(i0, j0), at(i0 + 1, j0), fx),
                      mix(at(i0, j0 + 1), at(i0 + 1, j0 + 1), fx), fy);
        // Linear in cos_i towards zero irradiance at grazing incidence.
        if (ci < cos_node(1)) {
            const float scale = std::clamp(ci / cos_node(1), 0.0f, 1.0f);
            const Entry n1 = mix(at(1, j0), at(1, j0 + 1), fy);
            r.t0 = n1.t0 * scale;
            r.t5 = n1.t5 * scale;
        }
        return r;
    }
};

constexpr float kShippedFitTable[] = {
#include "math/vmf_fit_table.inc"
};
static_assert(sizeof(kShippedFitTable) == sizeof(float) * 4 * kGgxFitCos * kGgxFitRough,
              "regenerate math/vmf_fit_table.inc with pbgi_vmf_bench --table");

const FitTable& fit_table() {
    static const FitTable table(kShippedFitTable);
    return table;
}

}  // namespace

std::vector<float> compute_ggx_fit_table() {
    const FitTable t;
    std::vector<float> out;
    for (const FitTable::Entry& e : t.e)
        out.insert(out.end(), {e.t0, e.t5, e.elevation, e.log_kappa});
    return out;
}

Color GgxLobe::eval(const Vec3& wi, const Vec3& wo) const {
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return Color(0.0f);
    const float a = std::max(alpha, kMinGgxAlpha);
    const Vec3 h = glm::normalize(wi + wo);
    const float s = 1.0f - std::clamp(glm::dot(wo, h), 0.0f, 1.0f);
    const Color f = f0 + (Color(1.0f) - f0) * (s * s * s * s * s);
    return f * (ggx_d(a, h.z) * ggx_v(a, wi.z, wo.z));
}

VmfLobe fit_ggx_lobe(const GgxLobe& lobe, const Vec3& wi, const Color& irradiance) {
    VmfLobe out;
    if (!(wi.z > 0.0f)) return out;
    const float rough = std::sqrt(std::max(lobe.alpha, kMinGgxAlpha));
    const FitTable::Entry e = fit_table().lookup(wi.z, rough);
    out.amplitude = irradiance * (lobe.f0 * (e.t0 - e.t5) + Color(e.t5));
    // The mean lies in the plane of incidence, `elevation` from the normal on the mirror side.
    const Vec2 tangent(-wi.x, -wi.y);
    const float tl = glm::length(tangent);
    const Vec2 t = tl > 1e-7f ? tangent / tl : Vec2(1.0f, 0.0f);
    const float se = std::sin(e.elevation), ce = std::cos(e.elevation);
    out.mean = glm::normalize(Vec3(t.x * se, t.y * se, ce));
    out.sharpness = std::min(kMaxVmfSharpness, std::exp(e.log_kappa));
    return out;
}

LobeFitError ggx_fit_error(const GgxLobe& lobe, const std::vector<IncidentLight>& lights,
                           const std::vector<VmfLobe>& approx, int n) {
    double err2 = 0, ref2 = 0, e_approx = 0, e_ref = 0;
    const float alpha = std::max(lobe.alpha, kMinGgxAlpha);
    const float inv_n2 = 1.0f / float(n * n);
    // Sum over strategies of their densities at wo (each strategy takes n^2 samples).
    auto pdf_sum = [&](const Vec3& wo) {
        float p = 1.0f / (2.0f * kPi);
        for (const IncidentLight& l : lights) {
            Vec3 h = l.wi + wo;
            const float len = glm::length(h);
            if (!(len > 0.0f) || !(l.wi.z > 0.0f)) continue;
            h /= len;
            const float oh = glm::dot(wo, h);
            if (oh > 0.0f && h.z > 0.0f) p += ggx_d(alpha, h.z) * h.z / (4.0f * oh);
        }
        return p;
    };
    auto visit = [&](const Vec3& wo) {
        if (!(wo.z > 0.0f)) return;
        const double w = inv_n2 / pdf_sum(wo);
        Color exact(0.0f), a(0.0f);
        for (const IncidentLight& l : lights) exact += lobe.eval(l.wi, wo) * l.irradiance * l.wi.z;
        for (const VmfLobe& v : approx) a += vmf_eval(v, wo);
        const double le = luminance(exact), la = luminance(a);
        err2 += w * (la - le) * (la - le);
        ref2 += w * le * le;
        e_approx += w * la;
        e_ref += w * le;
    };
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            const float u = (float(i) + 0.5f) / float(n), v = (float(j) + 0.5f) / float(n);
            visit(uniform_hemisphere(u, v));
            for (const IncidentLight& l : lights)
                if (l.wi.z > 0.0f) visit(reflect_about(l.wi, ggx_half_vector(alpha, u, v)));
        }
    }
    LobeFitError r;
    r.relative_l2 = ref2 > 0 ? std::sqrt(err2 / ref2) : 0.0;
    r.energy_ratio = e_ref > 0 ? e_approx / e_ref : 0.0;
    r.error2 = err2;
    r.exact2 = ref2;
    r.approx_energy = e_approx;
    r.exact_energy = e_ref;
    return r;
}

}  // namespace pbgi
