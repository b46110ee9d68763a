# pbgi: the command-line client (render locally; talk to pbgid).
find_package(OpenSSL REQUIRED)
file(GLOB PBGI_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(pbgi ${PBGI_CLIENT_SOURCES})
target_link_libraries(pbgi PRIVATE pbgi::core pbgi::json pbgi_warnings CLI11::CLI11
                      nlohmann_json::nlohmann_json OpenSSL::Crypto)
target_compile_definitions(pbgi PRIVATE PBGI_VERSION="${PROJECT_VERSION}")
