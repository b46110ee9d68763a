#include "image/image.h"

namespace pbgi {

Aov& Image::add_aov(const std::string& name, std::vector<std::string> channel_names) {
    Aov a;
    a.name = name;
    a.data.assign(size_t(width) * size_t(height) * channel_names.size(), 0.0f);
    a.channel_names = std::move(channel_names);
    aovs.push_back(std::move(a));
    return aovs.back();
}

const Aov* Image::find_aov(const std::string& name) const {
    for (const Aov& a : aovs)
        if (a.name == name) return &a;
    return nullptr;
}

}  // namespace pbgi
