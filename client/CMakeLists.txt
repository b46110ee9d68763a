# pbgi: the command-line client (render locally; talk to pbgid).
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
# Debian's cpp-httplib is a compiled library; its header must see the feature macros the .so was
# built with (as server/CMakeLists.txt says), and the client builds without the server too.
find_library(PBGI_CLIENT_HTTPLIB_LIBRARY NAMES cpp-httplib REQUIRED)

file(GLOB PBGI_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(pbgi ${PBGI_CLIENT_SOURCES})
target_link_libraries(pbgi PRIVATE pbgi::core pbgi::json pbgi::store pbgi_warnings CLI11::CLI11
                      nlohmann_json::nlohmann_json ${PBGI_CLIENT_HTTPLIB_LIBRARY} OpenSSL::SSL
                      OpenSSL::Crypto ZLIB::ZLIB Threads::Threads)
target_compile_definitions(pbgi PRIVATE PBGI_VERSION="${PROJECT_VERSION}"
                           CPPHTTPLIB_OPENSSL_SUPPORT CPPHTTPLIB_ZLIB_SUPPORT
                           CPPHTTPLIB_BROTLI_SUPPORT)
install(TARGETS pbgi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
