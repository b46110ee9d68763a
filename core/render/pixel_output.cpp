#include "render/pixel_output.h"

#include <limits>

namespace pbgi {

PixelOutput::PixelOutput(Image& image, bool aovs) : image_(image) {
    image.alpha.assign(image.pixels.size(), 0.0f);
    if (!aovs) return;
    // Pointers are taken after every add_aov: the vector of layers may reallocate.
    image.add_aov("direct", {"R", "G", "B"});
    image.add_aov("indirect", {"R", "G", "B"});
    image.add_aov("emission", {"R", "G", "B"});
    image.add_aov("albedo", {"R", "G", "B"});
    image.add_aov("normal", {"X", "Y", "Z"});
    image.add_aov("depth", {"Z"}).keeps_infinity = true;
    const size_t first = image.aovs.size() - 6;
    direct_ = image.aovs[first].data.data();
    indirect_ = image.aovs[first + 1].data.data();
    emission_ = image.aovs[first + 2].data.data();
    albedo_ = image.aovs[first + 3].data.data();
    normal_ = image.aovs[first + 4].data.data();
    depth_ = image.aovs[first + 5].data.data();
}

void PixelOutput::store(size_t i, const PixelSum& sum, int samples) {
    const double inv = 1.0 / double(samples);
    image_.pixels[i] = Color(sum.beauty * inv);
    image_.alpha[i] = float(double(sum.hits) * inv);
    if (!direct_) return;
    for (int c = 0; c < 3; ++c) {
        direct_[3 * i + c] = float(sum.direct[c] * inv);
        indirect_[3 * i + c] = float(sum.indirect[c] * inv);
        emission_[3 * i + c] = float(sum.emission[c] * inv);
        albedo_[3 * i + c] = float(sum.albedo[c] * inv);
        normal_[3 * i + c] = float(sum.normal[c] * inv);
    }
    depth_[i] =
        sum.hits > 0 ? float(sum.depth / double(sum.hits)) : std::numeric_limits<float>::infinity();
}

}  // namespace pbgi
