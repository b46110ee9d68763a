# pbgid: the render daemon (HTTP API, job queue, point-cloud cache). See api/openapi.yaml.
find_package(spdlog REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)  # Asio and Beast, header-only: the event transport
# libpqxx (Debian's libpqxx-dev, on libpq) for `--queue postgresql://...` (pg_database.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)

# Debian ships cpp-httplib as a compiled library without a CMake config. Its header must see the
# same feature macros the .so was built with (pkg-config Cflags), or the class layouts differ.
find_library(PBGI_HTTPLIB_LIBRARY NAMES cpp-httplib REQUIRED)
add_library(pbgi_httplib INTERFACE)
target_link_libraries(pbgi_httplib INTERFACE ${PBGI_HTTPLIB_LIBRARY} OpenSSL::SSL OpenSSL::Crypto
                      ZLIB::ZLIB Threads::Threads)
target_compile_definitions(pbgi_httplib INTERFACE CPPHTTPLIB_OPENSSL_SUPPORT
                           CPPHTTPLIB_ZLIB_SUPPORT CPPHTTPLIB_BROTLI_SUPPORT)

# Everything but main() is a static library, so C++ tests (tests/server_unit) link the scheduler
# and the cloud cache without the HTTP listener.
file(GLOB PBGID_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/transport/*.cpp)
list(REMOVE_ITEM PBGID_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
# util.cpp and cloud_file.cpp are compiled once, in pbgi::store (store/), which the client links too.
list(REMOVE_ITEM PBGID_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/util.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/cloud_file.cpp)
add_library(pbgid_server STATIC ${PBGID_SOURCES})
add_library(pbgi::server ALIAS pbgid_server)
target_include_directories(pbgid_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(pbgid_server PUBLIC PBGI_VERSION="${PROJECT_VERSION}")
target_link_libraries(pbgid_server
    PUBLIC pbgi::core pbgi::json pbgi::store spdlog::spdlog nlohmann_json::nlohmann_json
           CLI11::CLI11 pbgi_httplib SQLite::SQLite3 PkgConfig::PQXX OpenSSL::Crypto
           Threads::Threads Boost::headers
    PRIVATE pbgi_warnings)

# pbgid_build_info's commit label: git_commit.h is rewritten at every build, only when the
# commit (or the tree's dirtiness) changed, so it recompiles build_info.cpp alone.
set(PBGI_GIT_COMMIT_H ${CMAKE_CURRENT_BINARY_DIR}/generated/git_commit.h)
add_custom_target(pbgid_git_commit
    COMMAND ${CMAKE_COMMAND} -DOUT=${PBGI_GIT_COMMIT_H} -DSRC=${PROJECT_SOURCE_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/git_commit.cmake
    BYPRODUCTS ${PBGI_GIT_COMMIT_H}
    COMMENT "Recording the git commit for pbgid_build_info"
    VERBATIM)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/build_info.cpp PROPERTIES
    COMPILE_DEFINITIONS "PBGI_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\""
    OBJECT_DEPENDS ${PBGI_GIT_COMMIT_H})
add_dependencies(pbgid_server pbgid_git_commit)
target_include_directories(pbgid_server PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# The lock annotations checked alone: `cmake --build <clang build> --target pbgid_thread_safety`
# compiles the daemon's sources with -Wthread-safety and links nothing, so it needs no clang
# build of core (see server/thread_safety.h).
if(PBGI_THREAD_SAFETY_ANALYSIS)
    add_library(pbgid_thread_safety OBJECT EXCLUDE_FROM_ALL ${PBGID_SOURCES})
    target_include_directories(pbgid_thread_safety PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                               ${CMAKE_CURRENT_BINARY_DIR})
    target_compile_definitions(pbgid_thread_safety PRIVATE PBGI_VERSION="${PROJECT_VERSION}")
    target_link_libraries(pbgid_thread_safety
        PRIVATE pbgi::core pbgi::json pbgi::store spdlog::spdlog nlohmann_json::nlohmann_json
                CLI11::CLI11 pbgi_httplib SQLite::SQLite3 PkgConfig::PQXX OpenSSL::Crypto
                OpenEXR::OpenEXR pbgi_warnings)
    # build_info.cpp includes the generated commit header.
    add_dependencies(pbgid_thread_safety pbgid_git_commit)
    target_include_directories(pbgid_thread_safety PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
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
target_sources(pbgid_server PRIVATE ${PBGI_OPENAPI_CPP})

add_executable(pbgid main.cpp)
target_link_libraries(pbgid PRIVATE pbgi::server pbgi_warnings)
install(TARGETS pbgid RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
