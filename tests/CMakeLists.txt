find_package(Catch2 2 REQUIRED)
include(Catch)

# Unit and numeric tests: one Catch2 binary, each TEST_CASE registered with CTest.
file(GLOB PBGI_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_executable(pbgi_tests ${PBGI_UNIT_TESTS})
target_include_directories(pbgi_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# OpenEXR and stb_image: test_image_io writes EXRs the way other tools do and decodes PNGs.
target_link_libraries(pbgi_tests PRIVATE pbgi::core pbgi::json pbgi_warnings Catch2::Catch2
                      nlohmann_json::nlohmann_json OpenEXR::OpenEXR stb)
target_compile_definitions(pbgi_tests PRIVATE PBGI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(pbgi_tests PROPERTIES TIMEOUT 600)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/install/CMakeLists.txt)
    add_subdirectory(install)  # cmake --install into a temporary prefix
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/CMakeLists.txt)
    add_subdirectory(cli)
endif()
# Concurrency tests of pbgid's queue and point-cloud cache (tests/server_unit, tag
# [concurrency]): normal CTest tests here, and the ThreadSanitizer suite in .ci/run (tsan preset).
if(TARGET pbgid_server AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server_unit)
    file(GLOB PBGID_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server_unit/*.cpp)
    add_executable(pbgid_unit_tests ${PBGID_UNIT_TESTS} ${CMAKE_CURRENT_SOURCE_DIR}/unit/main.cpp
                                    ${CMAKE_CURRENT_SOURCE_DIR}/support/scenes.cpp)
    target_include_directories(pbgid_unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(pbgid_unit_tests PRIVATE pbgi::server pbgi_warnings Catch2::Catch2)
    target_compile_definitions(pbgid_unit_tests PRIVATE PBGI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    catch_discover_tests(pbgid_unit_tests TEST_PREFIX "server_unit." PROPERTIES TIMEOUT 300
                         LABELS server_unit)

    # The same tests with the server code (queue, cache, HTTP pool, SQLite calls) compiled with
    # ThreadSanitizer and linked against this build's uninstrumented core, which the tests run on
    # one thread: .ci/run builds it (not part of `all`) and runs it with halt_on_error=1. The
    # `tsan` preset instruments everything instead (core, TBB callers and all), for local runs.
    if(TARGET pbgid_server_tsan)
        add_executable(pbgid_unit_tests_tsan EXCLUDE_FROM_ALL ${PBGID_UNIT_TESTS}
                       ${CMAKE_CURRENT_SOURCE_DIR}/unit/main.cpp
                       ${CMAKE_CURRENT_SOURCE_DIR}/support/scenes.cpp)
        target_include_directories(pbgid_unit_tests_tsan PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
        target_link_libraries(pbgid_unit_tests_tsan PRIVATE pbgid_server_tsan pbgi_warnings
                              Catch2::Catch2)
        target_compile_definitions(pbgid_unit_tests_tsan
                                   PRIVATE PBGI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    endif()
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
    add_subdirectory(server)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cluster/CMakeLists.txt)
    add_subdirectory(cluster)  # pbgid nodes sharing PostgreSQL (label cluster, issue 17)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/browser/CMakeLists.txt)
    add_subdirectory(browser)  # the dashboard in headless Chromium (label browser)
endif()

# libFuzzer smoke run: tests/fuzz is its own clang project, built by the script in the build
# folder below; the script exits 0 with a message when clang or libclang-rt-14-dev is missing.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_short.sh)
    add_test(NAME fuzz.short COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_short.sh 20
                                     ${CMAKE_CURRENT_BINARY_DIR}/fuzz)
    set_tests_properties(fuzz.short PROPERTIES TIMEOUT 600 LABELS fuzz)
endif()
