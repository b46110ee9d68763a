#pragma once
/// 63-bit Morton (Z-order) codes of points in a box: 21 bits per axis, interleaved x, y, z. Sorting
/// by them keeps nearby points nearby (the octree build, grouping small triangles).
#include <algorithm>
#include <cstdint>

#include "math/vecmath.h"

namespace pbgi {

constexpr int kMortonBits = 21;

/// The low 21 bits of x, two zero bits after each.
inline uint64_t morton_spread_bits(uint64_t x) {
    x &= 0x1FFFFF;
    x = (x | x << 32) & 0x1F00000000FFFFull;
    x = (x | x << 16) & 0x1F0000FF0000FFull;
    x = (x | x << 8) & 0x100F00F00F00F00Full;
    x = (x | x << 4) & 0x10C30C30C30C30C3ull;
    x = (x | x << 2) & 0x1249249249249249ull;
    return x;
}

/// Code of p in box b, given inv_extent = 1 / b's extent per axis (0 where the extent is 0).
inline uint64_t morton_code(const Vec3& p, const Bounds3& b, const Vec3& inv_extent) {
    const Vec3 u = (p - b.lo) * inv_extent;
    const float scale = float((1u << kMortonBits) - 1);
    // Clamp to [0, 1] with NaN -> 0: a box wider than FLT_MAX has an infinite extent, so
    // inv_extent is 0 and inf * 0 is NaN, and converting NaN to an integer is undefined.
    auto cell = [scale](float t) { return t > 0.0f ? uint64_t(std::min(t, 1.0f) * scale) : 0; };
    return morton_spread_bits(cell(u.x)) << 2 | morton_spread_bits(cell(u.y)) << 1 |
           morton_spread_bits(cell(u.z));
}

}  // namespace pbgi
