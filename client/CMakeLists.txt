# pbgi: the command-line client (render locally; talk to pbgid).
# JSON settings -> core's key/value pairs, shared with pbgid (core itself stays JSON-free).
add_library(pbgi_settings_json STATIC settings_json.cpp)
target_include_directories(pbgi_settings_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pbgi_settings_json PUBLIC pbgi::core nlohmann_json::nlohmann_json
                      PRIVATE pbgi_warnings)

file(GLOB PBGI_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM PBGI_CLIENT_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/settings_json.cpp)
add_executable(pbgi ${PBGI_CLIENT_SOURCES})
target_link_libraries(pbgi PRIVATE pbgi::core pbgi_settings_json pbgi_warnings CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_compile_definitions(pbgi PRIVATE PBGI_VERSION="${PROJECT_VERSION}")
