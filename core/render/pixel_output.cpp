#include "render/pixel_output.h"

namespace pbgi {

PixelOutput::PixelOutput(Image& image, bool aovs) : image_(image) {
    if (!aovs) return;
    direct_ = image.add_aov("direct", {"R", "G", "B"}).data.data();
    indirect_ = image.add_aov("indirect", {"R", "G", "B"}).data.data();
    albedo_ = image.add_aov("albedo", {"R", "G", "B"}).data.data();
    normal_ = image.add_aov("normal", {"X", "Y", "Z"}).data.data();
    depth_ = image.add_aov("depth", {"Z"}).data.data();
}

void PixelOutput::store(size_t i, const PixelSum& sum, int samples) {
    const double inv = 1.0 / double(samples);
    image_.pixels[i] = Color(sum.beauty * inv);
    if (!direct_) return;
    for (int c = 0; c < 3; ++c) {
        direct_[3 * i + c] = float(sum.direct[c] * inv);
        indirect_[3 * i + c] = float(sum.indirect[c] * inv);
        albedo_[3 * i + c] = float(sum.albedo[c] * inv);
        normal_[3 * i + c] = float(sum.normal[c] * inv);
    }
    depth_[i] = float(sum.depth * inv);
}

}  // namespace pbgi
