#include "support/crop_metrics.h"

#include <cmath>

namespace pbgi::test {

double crop_mean(const Image& image, const char* aov) {
    const Aov* a = aov ? image.find_aov(aov) : nullptr;
    double sum = 0.0;
    int count = 0;
    for (int y = image.height / 4; y < 3 * image.height / 4; ++y)
        for (int x = image.width / 4; x < 3 * image.width / 4; ++x) {
            const size_t i = size_t(y) * size_t(image.width) + size_t(x);
            sum += a ? double(a->data[3 * i]) + a->data[3 * i + 1] + a->data[3 * i + 2]
                     : double(image.pixels[i].x) + image.pixels[i].y + image.pixels[i].z;
            ++count;
        }
    return sum / count;
}

double crop_rms(const Image& image, const Image& reference) {
    double sum = 0.0;
    int count = 0;
    for (int y = image.height / 4; y < 3 * image.height / 4; ++y)
        for (int x = image.width / 4; x < 3 * image.width / 4; ++x) {
            const Color a = image.at(x, y), b = reference.at(x, y);
            const double d = double(a.x + a.y + a.z) - double(b.x + b.y + b.z);
            sum += d * d;
            ++count;
        }
    return std::sqrt(sum / count) / crop_mean(reference);
}

}  // namespace pbgi::test
