#pragma once
/// Adaptive sampling (in the spirit of Cycles' adaptive sampling): every pixel takes a few
/// samples, then only pixels whose estimated error is still above the threshold, and their
/// neighbours, take more, doubling per round up to `spp`. PBGI's indirect term is noise-free, so
/// flat regions converge in the first round and the samples go to edges, penumbras and textures.
#include <cmath>
#include <cstdint>
#include <vector>

#include "math/vecmath.h"

namespace pbgi {

/// Running mean and variance of one pixel's sample luminance (Welford).
struct PixelVariance {
    int n = 0;
    double mean = 0.0, m2 = 0.0;
    void add(double y) {
        ++n;
        const double d = y - mean;
        mean += d / n;
        m2 += d * (y - mean);
    }
    /// Squared relative standard error of the pixel mean, on relMSE's scale: var / n over
    /// mean^2 + 0.01 (the same epsilon as image/metrics.h, so the threshold bounds relMSE).
    double relative_error2() const {
        if (n < 2) return 1e30;
        const double var = m2 / double(n - 1);
        return var / double(n) / (mean * mean + 0.01);
    }
};

/// The rounds' schedule: the first round's sample count and when a pixel stops.
struct AdaptiveSchedule {
    int spp = 1;                 ///< the most samples a pixel takes
    double noise_threshold = 0;  ///< relative standard error to reach; 0 = every pixel takes spp
    /// Measured on five suite scenes at preview and draft: 4 instead of 8 costs 15-20% less
    /// render time for 5-10% more relMSE, a better trade at any target (Cycles' error falls as
    /// about time^-1.35, so time is worth more than error there).
    static constexpr int kFirstRound = 4;

    bool adaptive() const { return noise_threshold > 0.0 && spp > kFirstRound; }
    int first_round() const { return adaptive() ? kFirstRound : spp; }
    int next_round(int n) const { return std::min(spp, 2 * n); }
    bool converged(const PixelVariance& v) const {
        return v.relative_error2() < noise_threshold * noise_threshold;
    }
};

/// Marks as active every pixel of a w x h tile that is not converged or touches one that is not
/// (8-neighbourhood), so a penumbra's unlucky first samples are caught by their neighbours.
inline int dilate_active(const std::vector<uint8_t>& unconverged, int w, int h,
                         std::vector<uint8_t>& active) {
    int count = 0;
    active.assign(unconverged.size(), 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            bool on = false;
            for (int dy = -1; dy <= 1 && !on; ++dy)
                for (int dx = -1; dx <= 1 && !on; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    on = xx >= 0 && yy >= 0 && xx < w && yy < h &&
                         unconverged[size_t(yy) * size_t(w) + size_t(xx)];
                }
            active[size_t(y) * size_t(w) + size_t(x)] = on;
            count += on;
        }
    return count;
}

}  // namespace pbgi
