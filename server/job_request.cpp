#include "job_request.h"

#include <charconv>
#include <cmath>
#include <set>

#include "api_error.h"
#include "render/camera.h"
#include "settings_json.h"
#include "util/error.h"

namespace pbgi::server {
namespace {

ApiError bad(const std::string& where, const std::string& message) {
    return ApiError(400, "invalid_request", message, where);
}

int64_t get_int(const Json& j, const std::string& key, int64_t lo, int64_t hi) {
    const Json& v = j.at(key);
    if (!v.is_number_integer() &&
        !(v.is_number_float() && v.get<double>() == std::floor(v.get<double>())))
        throw bad(key, "must be an integer");
    double d = v.get<double>();
    if (d < double(lo) || d > double(hi))
        throw bad(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return int64_t(d);
}

Vec3 get_vec3(const Json& j, const std::string& where) {
    if (!j.is_array() || j.size() != 3) throw bad(where, "must be an array of 3 numbers");
    Vec3 v;
    for (int i = 0; i < 3; ++i) {
        if (!j[size_t(i)].is_number()) throw bad(where, "must be an array of 3 numbers");
        double d = j[size_t(i)].get<double>();
        if (!std::isfinite(d) || std::fabs(d) > 1e18) throw bad(where, "must be finite");
        v[i] = float(d);
    }
    return v;
}

Json normalize_camera(const Json& c, int scene_cameras) {
    if (c.is_number()) {
        if (!c.is_number_integer()) throw bad("camera", "an index must be an integer");
        int64_t i = c.get<int64_t>();
        if (i < 0 || i >= std::max(1, scene_cameras))
            throw bad("camera", "camera " + std::to_string(i) + " out of range: the scene has " +
                                    std::to_string(scene_cameras) + " cameras");
        return c;
    }
    if (!c.is_object())
        throw bad("camera", "must be an index or {position, look_at, up, yfov_deg}");
    static const std::set<std::string> keys = {"position", "look_at", "up", "yfov_deg"};
    for (const auto& [k, _] : c.items())
        if (!keys.count(k)) throw bad("camera." + k, "unknown camera key");
    if (!c.contains("position") || !c.contains("look_at"))
        throw bad("camera", "needs position and look_at");
    Vec3 p = get_vec3(c["position"], "camera.position");
    Vec3 at = get_vec3(c["look_at"], "camera.look_at");
    Vec3 up = c.contains("up") ? get_vec3(c["up"], "camera.up") : Vec3(0, 1, 0);
    Vec3 fwd = at - p;
    if (!(glm::length(fwd) > 0.0f)) throw bad("camera.look_at", "must differ from position");
    fwd = glm::normalize(fwd);
    if (!(glm::length(glm::cross(fwd, up)) > 1e-6f * glm::length(up)))
        throw bad("camera.up", "must not be parallel to the view direction");
    double yfov = 45.0;
    if (c.contains("yfov_deg")) {
        if (!c["yfov_deg"].is_number()) throw bad("camera.yfov_deg", "must be a number");
        yfov = c["yfov_deg"].get<double>();
        if (!(yfov > 0.1 && yfov < 179.0)) throw bad("camera.yfov_deg", "must be in (0.1, 179)");
    }
    return Json{{"position", {p.x, p.y, p.z}},
                {"look_at", {at.x, at.y, at.z}},
                {"up", {up.x, up.y, up.z}},
                {"yfov_deg", yfov}};
}

}  // namespace

Json normalize_job_request(const Json& body, int scene_cameras, const RequestLimits& limits) {
    if (!body.is_object()) throw bad("", "the job must be a JSON object");
    static const std::set<std::string> keys = {"scene",    "camera",  "width",   "height",
                                               "settings", "outputs", "priority"};
    for (const auto& [k, _] : body.items())
        if (!keys.count(k)) throw bad(k, "unknown field");
    Json out;
    out["scene"] = body.at("scene");
    out["width"] = body.contains("width") ? get_int(body, "width", 1, limits.max_dimension) : 256;
    out["height"] =
        body.contains("height") ? get_int(body, "height", 1, limits.max_dimension) : 256;
    if (body.contains("camera") && !body["camera"].is_null())
        out["camera"] = normalize_camera(body["camera"], scene_cameras);
    else
        out["camera"] = nullptr;
    out["priority"] = body.contains("priority") ? get_int(body, "priority", 0, 100) : 50;

    Json settings = body.contains("settings") ? body["settings"] : Json::object();
    if (!settings.is_object()) throw bad("settings", "must be an object");
    // Parse and validate now, so a bad setting is a 400 at submission and never a failed job.
    // The job keeps the canonical typed form (every setting), the same by every route.
    RenderJob job;
    job.settings = apply_settings(settings_from_json(settings));
    job.width = out["width"].get<int>();
    job.height = out["height"].get<int>();
    job.max_pixels = limits.max_samples;
    check_job_limits(job);
    out["settings"] = canonical_json(job.settings);

    Json outputs = body.contains("outputs") ? body["outputs"] : Json::array({"exr", "png"});
    if (!outputs.is_array() || outputs.empty()) throw bad("outputs", "must be a non-empty array");
    std::set<std::string> seen;
    for (const Json& o : outputs) {
        if (!o.is_string() || (o != "exr" && o != "png"))
            throw bad("outputs", "each output must be \"exr\" or \"png\"");
        seen.insert(o.get<std::string>());
    }
    out["outputs"] = Json(std::vector<std::string>(seen.begin(), seen.end()));
    return out;
}

Json job_body_from_query(const std::vector<std::pair<std::string, std::string>>& params,
                         const std::string& scene_id) {
    Json body = {{"scene", scene_id}, {"outputs", {"png"}}};
    Json settings = Json::object();
    std::set<std::string> seen;
    for (const auto& param : params) {
        const std::string& k = param.first;
        const std::string& v = param.second;  // a lambda may not capture a binding in C++17
        if (!seen.insert(k).second) throw bad(k, "given more than once");
        auto as_int = [&](const std::string& key) {
            int64_t x = 0;
            auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
            if (ec != std::errc() || p != v.data() + v.size()) throw bad(key, "must be an integer");
            return x;
        };
        if (k == "width" || k == "height" || k == "camera" || k == "priority") {
            body[k] = as_int(k);
        } else if (k == "format") {
            if (v != "png" && v != "exr") throw bad("format", "must be png or exr");
            body["outputs"] = Json::array({v});
        } else {
            settings[k] = setting_json(parse_setting(k, v));  // typed, as a JSON body has it
        }
    }
    body["settings"] = settings;
    return body;
}

RenderJob make_render_job(const Json& request, const Scene& scene, const RequestLimits& limits) {
    RenderJob job;
    job.width = request.at("width").get<int>();
    job.height = request.at("height").get<int>();
    // Typed values, read as they are (rows stored before the canonical form: text too).
    job.settings = apply_settings(settings_from_json(request.value("settings", Json::object())));
    job.max_pixels = limits.max_samples;
    const Json& c = request.at("camera");
    if (c.is_null()) {
        job.camera = select_camera(scene, -1);
    } else if (c.is_number()) {
        const int index = c.get<int>();
        // Index 0 of a scene without cameras is its default framing camera.
        job.camera = select_camera(scene, scene.cameras.empty() && index == 0 ? -1 : index);
    } else {
        Camera cam;
        cam.position = get_vec3(c["position"], "camera.position");
        Vec3 at = get_vec3(c["look_at"], "camera.look_at");
        Vec3 up = get_vec3(c["up"], "camera.up");
        cam.forward = glm::normalize(at - cam.position);
        cam.up = glm::normalize(up - glm::dot(up, cam.forward) * cam.forward);
        cam.yfov = float(c["yfov_deg"].get<double>() * kPi / 180.0);
        cam.name = "request";
        job.camera = cam;
    }
    check_job_limits(job);
    return job;
}

}  // namespace pbgi::server
