# pbgi::json: core's types as JSON (settings in and out, the settings schema and docs), linked by
# both the client and the daemon so that neither depends on the other and core stays JSON-free.
add_library(pbgi_json STATIC settings_json.cpp settings_docs.cpp image_metadata.cpp)
add_library(pbgi::json ALIAS pbgi_json)
target_include_directories(pbgi_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pbgi_json PUBLIC pbgi::core nlohmann_json::nlohmann_json
                      PRIVATE pbgi_warnings)
