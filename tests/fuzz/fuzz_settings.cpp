// libFuzzer target: pbgi::parse_settings. The input is split into lines, each at its first '='
// into key and value (a line without '=' is a key with an empty value).
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "render/settings.h"
#include "util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::vector<std::pair<std::string, std::string>> pairs;
    const std::string text(reinterpret_cast<const char*>(data), size);
    size_t start = 0;
    while (start <= text.size()) {
        size_t end = text.find('\n', start);
        if (end == std::string::npos) end = text.size();
        const std::string line = text.substr(start, end - start);
        const size_t eq = line.find('=');
        if (!line.empty()) {
            if (eq == std::string::npos)
                pairs.emplace_back(line, "");
            else
                pairs.emplace_back(line.substr(0, eq), line.substr(eq + 1));
        }
        start = end + 1;
    }
    try {
        pbgi::RenderSettings s = pbgi::parse_settings(pairs);
        (void)pbgi::bake_key(s);
        (void)pbgi::describe(s);
    } catch (const pbgi::Error&) {
        // InvalidSettings naming the key: the expected answer.
    }
    return 0;
}
