find_package(Catch2 2 REQUIRED)
include(Catch)

# Under ThreadSanitizer renders run several times slower: CTest's timeouts (here and in
# tests/server) and the daemon harness's waits (tests/server/harness.py reads the environment
# variable of the same name) grow by this integer factor, so the whole suite can pass there
# (bench/tsan_full.sh). 1 in every other build.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=thread")
    set(PBGI_TEST_TIME_SCALE_DEFAULT 8)
else()
    set(PBGI_TEST_TIME_SCALE_DEFAULT 1)
endif()
set(PBGI_TEST_TIME_SCALE ${PBGI_TEST_TIME_SCALE_DEFAULT} CACHE STRING
    "integer factor on the test timeouts and the daemon tests' waits (8 under TSan)")
math(EXPR PBGI_UNIT_TIMEOUT "600 * ${PBGI_TEST_TIME_SCALE}")

# Unit and numeric tests: one Catch2 binary, each TEST_CASE registered with CTest.
file(GLOB PBGI_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_executable(pbgi_tests ${PBGI_UNIT_TESTS})
target_include_directories(pbgi_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# OpenEXR and stb_image: test_image_io writes EXRs the way other tools do and decodes PNGs.
target_link_libraries(pbgi_tests PRIVATE pbgi::core pbgi::json pbgi_warnings Catch2::Catch2
                      nlohmann_json::nlohmann_json OpenEXR::OpenEXR stb)
target_compile_definitions(pbgi_tests PRIVATE PBGI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(pbgi_tests PROPERTIES TIMEOUT ${PBGI_UNIT_TIMEOUT})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/install/CMakeLists.txt)
    add_subdirectory(install)  # cmake --install into a temporary prefix
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/CMakeLists.txt)
    add_subdirectory(cli)
endif()
# Concurrency tests of pbgid's queue and point-cloud cache (tests/server_unit, tag
# [concurrency]): normal CTest tests here; under the tsan preset (.ci/run, bench/tsan_full.sh) the
# same tests with everything instrumented.
if(TARGET pbgid_server AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server_unit)
    file(GLOB PBGID_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server_unit/*.cpp)
    add_executable(pbgid_unit_tests ${PBGID_UNIT_TESTS} ${CMAKE_CURRENT_SOURCE_DIR}/unit/main.cpp
                                    ${CMAKE_CURRENT_SOURCE_DIR}/support/scenes.cpp)
    target_include_directories(pbgid_unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(pbgid_unit_tests PRIVATE pbgi::server pbgi_warnings Catch2::Catch2)
    target_compile_definitions(pbgid_unit_tests PRIVATE PBGI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    math(EXPR PBGI_SERVER_UNIT_TIMEOUT "300 * ${PBGI_TEST_TIME_SCALE}")
    catch_discover_tests(pbgid_unit_tests TEST_PREFIX "server_unit." PROPERTIES
                         TIMEOUT ${PBGI_SERVER_UNIT_TIMEOUT} LABELS server_unit)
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
