# pbgid: the render daemon (HTTP API, job queue, point-cloud cache). See api/openapi.yaml.
find_package(spdlog REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

# Debian ships cpp-httplib as a compiled library without a CMake config. Its header must see the
# same feature macros the .so was built with (pkg-config Cflags), or the class layouts differ.
find_library(PBGI_HTTPLIB_LIBRARY NAMES cpp-httplib REQUIRED)
add_library(pbgi_httplib INTERFACE)
target_link_libraries(pbgi_httplib INTERFACE ${PBGI_HTTPLIB_LIBRARY} OpenSSL::SSL OpenSSL::Crypto
                      ZLIB::ZLIB Threads::Threads)
target_compile_definitions(pbgi_httplib INTERFACE CPPHTTPLIB_OPENSSL_SUPPORT
                           CPPHTTPLIB_ZLIB_SUPPORT CPPHTTPLIB_BROTLI_SUPPORT)

file(GLOB PBGID_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(pbgid ${PBGID_SOURCES})
target_compile_definitions(pbgid PRIVATE PBGI_VERSION="${PROJECT_VERSION}")
target_link_libraries(pbgid PRIVATE pbgi::core pbgi_settings_json pbgi_warnings spdlog::spdlog
                      nlohmann_json::nlohmann_json CLI11::CLI11 pbgi_httplib SQLite::SQLite3
                      OpenSSL::Crypto Threads::Threads)
install(TARGETS pbgid RUNTIME DESTINATION bin)
