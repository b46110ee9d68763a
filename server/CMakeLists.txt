# pbgid: the render daemon (HTTP API, job queue, point-cloud cache). See api/openapi.yaml.
find_package(spdlog REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)  # Asio and Beast, header-only: the event transport

# Debian ships cpp-httplib as a compiled library without a CMake config. Its header must see the
# same feature macros the .so was built with (pkg-config Cflags), or the class layouts differ.
find_library(PBGI_HTTPLIB_LIBRARY NAMES cpp-httplib REQUIRED)
add_library(pbgi_httplib INTERFACE)
target_link_libraries(pbgi_httplib INTERFACE ${PBGI_HTTPLIB_LIBRARY} OpenSSL::SSL OpenSSL::Crypto
                      ZLIB::ZLIB Threads::Threads)
target_compile_definitions(pbgi_httplib INTERFACE CPPHTTPLIB_OPENSSL_SUPPORT
                           CPPHTTPLIB_ZLIB_SUPPORT CPPHTTPLIB_BROTLI_SUPPORT)

# Everything but main() is a static library, so C++ tests (tests/server_unit, also built under
# ThreadSanitizer) link the scheduler and the cloud cache without the HTTP listener.
file(GLOB PBGID_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/transport/*.cpp)
list(REMOVE_ITEM PBGID_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(pbgid_server STATIC ${PBGID_SOURCES})
add_library(pbgi::server ALIAS pbgid_server)
target_include_directories(pbgid_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(pbgid_server PUBLIC PBGI_VERSION="${PROJECT_VERSION}")
target_link_libraries(pbgid_server
    PUBLIC pbgi::core pbgi::json spdlog::spdlog nlohmann_json::nlohmann_json
           CLI11::CLI11 pbgi_httplib SQLite::SQLite3 OpenSSL::Crypto Threads::Threads
           Boost::headers
    PRIVATE pbgi_warnings)

# The same library compiled with ThreadSanitizer, for tests/server_unit's TSan run in .ci/run
# (built only when asked for; it links the uninstrumented core of this build).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND NOT PBGI_SANITIZE)
    add_library(pbgid_server_tsan STATIC EXCLUDE_FROM_ALL ${PBGID_SOURCES})
    target_include_directories(pbgid_server_tsan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(pbgid_server_tsan PUBLIC PBGI_VERSION="${PROJECT_VERSION}")
    target_link_libraries(pbgid_server_tsan
        PUBLIC pbgi::core pbgi::json spdlog::spdlog nlohmann_json::nlohmann_json
               CLI11::CLI11 pbgi_httplib SQLite::SQLite3 OpenSSL::Crypto Threads::Threads
               Boost::headers
        PRIVATE pbgi_warnings)
    target_compile_options(pbgid_server_tsan PUBLIC -fsanitize=thread -fno-omit-frame-pointer)
    target_link_options(pbgid_server_tsan PUBLIC -fsanitize=thread)
endif()

include(dashboard/dashboard.cmake)  # the browser dashboard, embedded (issue 15)

# The API spec, embedded the same way and served at GET /v1/openapi.yaml (issue 14).
set(PBGI_OPENAPI_CPP ${CMAKE_CURRENT_BINARY_DIR}/openapi_asset.cpp)
add_custom_command(
    OUTPUT ${PBGI_OPENAPI_CPP}
    COMMAND ${CMAKE_COMMAND} -DOUT=${PBGI_OPENAPI_CPP} -DSRC=${PROJECT_SOURCE_DIR}/api
            -DFILES=openapi.yaml -DFUNC=openapi_assets -DHEADER=openapi_asset.h
            -P ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/embed.cmake
    DEPENDS ${PROJECT_SOURCE_DIR}/api/openapi.yaml ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/embed.cmake
    COMMENT "Embedding api/openapi.yaml"
    VERBATIM)
foreach(t pbgid_server pbgid_server_tsan)
    if(TARGET ${t})
        target_sources(${t} PRIVATE ${PBGI_OPENAPI_CPP})
    endif()
endforeach()

add_executable(pbgid main.cpp)
target_link_libraries(pbgid PRIVATE pbgi::server pbgi_warnings)
install(TARGETS pbgid RUNTIME DESTINATION bin)
