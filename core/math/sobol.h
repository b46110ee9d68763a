#pragma once
/// Owen-scrambled Sobol points with hash-based shuffling (Burley 2020, "Practical Hash-based Owen
/// Scrambling", JCGT 9(4)); the sequence Cycles calls Sobol-Burley. Each (seed, dimension pair)
/// gives an independent randomisation of the 2D Sobol (0, 2)-sequence, so a pixel that draws sample
/// i of its own seed gets stratified points for ANY prefix length (a (0, m, 2)-net at every power
/// of two), and pixels with different seeds are decorrelated. Higher dimensions are padded with
/// further independently shuffled 2D pairs, as Burley does. Pure functions of their arguments, so
/// images stay bit-identical for any thread count.
#include <cstdint>

#include "math/vecmath.h"

namespace pbgi {

namespace sobol_detail {

/// Generator matrix columns of Sobol's second dimension (primitive polynomial x + 1):
/// v_0 = 2^31, v_k = v_{k-1} ^ (v_{k-1} >> 1). The first dimension is the van der Corput sequence
/// (bit reversal).
struct SecondDimension {
    uint32_t v[32];
    constexpr SecondDimension() : v() {
        v[0] = 0x80000000u;
        for (int k = 1; k < 32; ++k) v[k] = v[k - 1] ^ (v[k - 1] >> 1);
    }
};
inline constexpr SecondDimension kSecond{};

inline uint32_t reverse_bits(uint32_t x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0F0F0F0Fu) | ((x & 0x0F0F0F0Fu) << 4);
    x = ((x >> 8) & 0x00FF00FFu) | ((x & 0x00FF00FFu) << 8);
    return (x >> 16) | (x << 16);
}

/// Sobol's second dimension of the index whose bit-reversal is `x`: the XOR of kSecond.v[k] over
/// the set bits k of the index, in five word steps instead of a loop over (scrambled, so about 32
/// unpredictable) bits. v_k's bit 31 - j is C(k, j) mod 2, which by Lucas' theorem is 1 iff j's
/// bits lie within k's; so output bit q is the XOR of x's bits p whose bits lie within q's, a
/// subset-sum transform over the 5-bit positions, one step per position bit. Equal to the loop
/// for every input (both are linear over GF(2); tests/unit/test_sampling.cpp checks every basis
/// vector).
inline uint32_t second_dimension(uint32_t x) {
    x ^= (x << 1) & 0xAAAAAAAAu;
    x ^= (x << 2) & 0xCCCCCCCCu;
    x ^= (x << 4) & 0xF0F0F0F0u;
    x ^= (x << 8) & 0xFF00FF00u;
    x ^= (x << 16) & 0xFFFF0000u;
    return x;
}

/// Laine-Karras style permutation: an Owen scramble of the bit-reversed value (Burley 2020, fig. 5,
/// with the improved constants of Vegdahl's hash).
inline uint32_t laine_karras(uint32_t x, uint32_t seed) {
    x ^= x * 0x3D20ADEAu;
    x += seed;
    x *= (seed >> 16) | 1u;
    x ^= x * 0x05526C56u;
    x ^= x * 0x53A22864u;
    return x;
}

/// Nested uniform (Owen) scramble of a 32-bit fixed-point value in [0, 1).
inline uint32_t owen_scramble(uint32_t x, uint32_t seed) {
    return reverse_bits(laine_karras(reverse_bits(x), seed));
}

inline uint32_t hash_combine(uint32_t seed, uint32_t v) {
    return seed ^ (v + 0x9E3779B9u + (seed << 6) + (seed >> 2));
}

inline float to_unit(uint32_t x) {
    // 24 bits, so the result is never rounded up to 1.
    return float(x >> 8) * 0x1p-24f;
}

}  // namespace sobol_detail

/// Point `index` of the shuffled, Owen-scrambled 2D Sobol sequence selected by `seed` and
/// `dimension` (the pair number: 0 for film positions, then one per use). In [0, 1)^2.
inline Vec2 sobol_2d(uint32_t index, uint32_t seed, uint32_t dimension) {
    using namespace sobol_detail;
    const uint32_t s = hash_u32(hash_combine(seed, dimension * 0x632BE5ABu + 1u));
    const uint32_t i = owen_scramble(index, s);  // shuffles the order; prefixes stay nets
    const uint32_t x = reverse_bits(i);
    const uint32_t y = second_dimension(x);
    return Vec2(to_unit(owen_scramble(x, hash_u32(s ^ 0xA511E9B3u))),
                to_unit(owen_scramble(y, hash_u32(s ^ 0x63D83595u))));
}

/// The 2D pairs a camera sample draws from its pixel's sequence.
enum SobolPair : uint32_t {
    kSobolFilm = 0,       ///< position inside the pixel
    kSobolGlossy = 1,     ///< glossy receivers' traced lobe
    kSobolEmitters = 16,  ///< + emitter index: points on emissive triangles
};

}  // namespace pbgi
