#include "strict_json.h"

#include <set>
#include <vector>

#include "api_error.h"

namespace pbgi::server {

Json parse_json_body(const std::string& body, int max_depth) {
    if (body.empty())
        throw ApiError(400, "invalid_json", "empty body; expected a JSON object", "body");
    if (json_depth(body, max_depth) > max_depth)
        throw ApiError(400, "invalid_json",
                       "JSON nested deeper than " + std::to_string(max_depth) + " levels", "body");
    // The parser reports each key before its value: one frame per open object or array keeps
    // the keys seen so far and the path for `where`.
    struct Frame {
        bool object;
        std::string path, last_key;
        std::set<std::string> keys;
    };
    std::vector<Frame> stack;
    auto child_path = [&]() -> std::string {
        if (stack.empty()) return "";
        const Frame& f = stack.back();
        if (!f.object) return f.path + "[]";
        return f.path.empty() ? f.last_key : f.path + "." + f.last_key;
    };
    using Event = Json::parse_event_t;
    Json::parser_callback_t check = [&](int, Event event, Json& parsed) {
        switch (event) {
            case Event::object_start:
            case Event::array_start:
                stack.push_back({event == Event::object_start, child_path(), "", {}});
                break;
            case Event::object_end:
            case Event::array_end:
                if (!stack.empty()) stack.pop_back();
                break;
            case Event::key: {
                Frame& f = stack.back();
                f.last_key = parsed.get<std::string>();
                if (!f.keys.insert(f.last_key).second)
                    throw ApiError(400, "invalid_json",
                                   "key \"" + f.last_key + "\" given twice in one object",
                                   child_path());
                break;
            }
            default:
                break;
        }
        return true;
    };
    try {
        return Json::parse(body, check);
    } catch (const Json::parse_error& e) {
        throw ApiError(400, "invalid_json", e.what(), "body");
    }
}

}  // namespace pbgi::server
