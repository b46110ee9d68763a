// Scenes: upload (content-addressed), list, read, delete.
#include <spdlog/spdlog.h>

#include "http_request.h"
#include "http_response.h"
#include "routes.h"

namespace pbgi::server {

SceneRow upload_scene(ApiContext& c, const Request& req, const std::string& body, bool* created) {
    const std::string format = scene_format(req);
    if (body.empty()) throw ApiError(400, "invalid_scene", "empty body", "body");
    precheck_scene_body(body, format, c.config.max_gltf_json_depth);
    check_free_disk(c.config, body.size());
    return c.scenes.store(body, format, created);
}

void add_scene_routes(RouteTable& t, ApiContext& c) {
    t.add(
        "POST", "/v1/scenes", "/v1/scenes",
        [&c](const Request& req, Response& res) {
            bool created = false;
            SceneRow row = upload_scene(c, req, req.body, &created);
            res.set_header("Location", "/v1/scenes/" + row.id);
            send_json(res, created ? 201 : 200, row.info);
            if (created) spdlog::info("scene {} stored ({} bytes)", row.id, row.bytes);
        },
        BodyKind::Upload);
    t.add("GET", "/v1/scenes", "/v1/scenes", [&c](const Request&, Response& res) {
        Json list = Json::array();
        for (const SceneRow& r : c.db.list_scenes()) list.push_back(r.info);
        send_json(res, 200, {{"scenes", list}});
    });
    t.add("GET", R"(/v1/scenes/([^/]+))", "/v1/scenes/{id}",
          [&c](const Request& req, Response& res) {
              const std::string id = path_id(req, kSceneIdLength, "scene");
              auto row = c.db.get_scene(id);
              if (!row) throw ApiError(404, "not_found", "scene " + id + " not found", "id");
              // Content-addressed: the id is the SHA-256 of the scene's bytes, so its tag.
              if (not_modified(req, res, "\"" + id + "\"")) return;
              send_json(res, 200, row->info);
          });
    t.add("DELETE", R"(/v1/scenes/([^/]+))", "/v1/scenes/{id}",
          [&c](const Request& req, Response& res) {
              const std::string id = path_id(req, kSceneIdLength, "scene");
              // One transaction checks for jobs and deletes (a submit racing us either lands
              // first and gets its job run, or after and gets 404).
              const int64_t n = c.scenes.remove_if_unused(id);
              if (n < 0) throw ApiError(404, "not_found", "scene " + id + " not found", "id");
              if (n > 0)
                  throw ApiError(409, "conflict",
                                 std::to_string(n) + " queued or running jobs use this scene",
                                 "id");
              c.cache.erase_scene(id);
              res.status = 204;
          });
}

}  // namespace pbgi::server
