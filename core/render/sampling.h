#pragma once
/// Sampling helpers for the path tracer: a counter-seeded random stream per camera sample, the
/// renderer's stratified pixel positions, and the warps from [0,1)^2 to directions and points.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "math/mis.h"
#include "math/vecmath.h"
#include "math/warp.h"

namespace pbgi {

/// SplitMix64 finaliser: a bijection on 64-bit integers, used to turn (seed, pixel, sample) keys
/// into well-mixed generator seeds.
inline uint64_t splitmix64(uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

/// PCG32 (O'Neill 2014, XSH-RR): one independent stream per camera sample, so a pixel's value
/// depends only on (seed, pixel, sample) and never on which thread rendered it.
class Pcg32 {
  public:
    /// Distinct `sequence` values select distinct streams.
    Pcg32(uint64_t seed, uint64_t sequence) : inc_((sequence << 1u) | 1u) {
        next_u32();
        state_ += seed;
        next_u32();
    }
    uint32_t next_u32() {
        const uint64_t old = state_;
        state_ = old * 6364136223846793005ull + inc_;
        const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
        const uint32_t rot = uint32_t(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
    }
    /// Uniform in [0, 1) with 24 bits, so it never rounds up to 1.
    float next_float() { return u32_to_unit(next_u32()); }
    Vec2 next_2d() {
        const float u = next_float();
        return Vec2(u, next_float());
    }

  private:
    uint64_t state_ = 0;
    uint64_t inc_;
};

/// The generator of camera sample `s` of pixel `pixel_id` for render seed `seed`.
inline Pcg32 sample_generator(uint32_t seed, uint32_t pixel_id, uint32_t s) {
    const uint64_t key = (uint64_t(pixel_id) << 32) | uint64_t(s);  // unique per (pixel, sample)
    return Pcg32(splitmix64(uint64_t(seed) ^ 0xD1B54A32D192ED03ull), splitmix64(key));
}

/// The 32-bit stream id the PBGI renderer gives camera sample s of a pixel (render/renderer.cpp);
/// the path tracer uses it for film positions so both methods see the same primary rays.
inline uint32_t camera_stream(uint32_t pixel_id, uint32_t seed, int s) {
    return hash_u32(pixel_id ^ seed * 0x9E3779B9u) + uint32_t(s) * 0x68E31DA4u;
}

/// The seed of a pixel's Owen-scrambled Sobol sequence (math/sobol.h) for render seed `seed`.
inline uint32_t pixel_sequence(uint32_t pixel_id, uint32_t seed) {
    return hash_u32(pixel_id * 0x9E3779B1u ^ hash_u32(seed + 0x7F4A7C15u));
}

/// Stratified sample s of n inside a pixel: a k x m grid with a hashed jitter per cell; the pixel
/// centre when n = 1 (the same pattern as render/renderer.cpp).
inline Vec2 stratified_pixel_sample(int s, int n, uint32_t stream) {
    const int k = std::max(1, int(std::ceil(std::sqrt(float(n)))));
    const int m = (n + k - 1) / k;
    const uint32_t h = hash_u32(stream ^ uint32_t(s) * 0x27D4EB2Fu);
    if (n == 1) return Vec2(0.5f);
    const float jx = u32_to_unit(h), jy = u32_to_unit(hash_u32(h + 0x165667B1u));
    return Vec2((float(s % k) + jx) / float(k), (float(s / k) + jy) / float(m));
}

/// Uniform barycentrics (b1, b2) on a triangle (pbrt-v4's square-root warp); b0 = 1 - b1 - b2.
inline Vec2 uniform_triangle(Vec2 u) {
    const float su = std::sqrt(u.x);
    return Vec2(u.y * su, 1.0f - su);
}

}  // namespace pbgi
