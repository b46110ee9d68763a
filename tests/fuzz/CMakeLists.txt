# libFuzzer harnesses: a separate CMake project so the default (GCC) build never sees them.
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++   (tests/fuzz/run_short.sh does this)
# Every source a harness reaches, tinygltf's implementation included, is compiled here with the
# fuzz flags, because Debian's libtinygltf.so is not instrumented.
cmake_minimum_required(VERSION 3.25)
project(pbgi_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "pbgi_fuzz needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

get_filename_component(PBGI_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
set(PBGI_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                    -fno-omit-frame-pointer)
add_compile_definitions(GLM_FORCE_XYZW_ONLY)
include_directories(${PBGI_ROOT}/core /usr/include/stb)

find_package(glm REQUIRED)
find_package(TBB REQUIRED)

file(GLOB PBGI_FUZZ_SCENE CONFIGURE_DEPENDS ${PBGI_ROOT}/core/scene/*.cpp)
file(GLOB PBGI_FUZZ_UTIL CONFIGURE_DEPENDS ${PBGI_ROOT}/core/util/*.cpp)

# Core pieces built once with the fuzz instrumentation.
add_library(fuzz_scene STATIC ${PBGI_FUZZ_SCENE} ${PBGI_FUZZ_UTIL})
target_link_libraries(fuzz_scene PUBLIC glm::glm TBB::tbb stb)

add_executable(fuzz_gltf fuzz_gltf.cpp)
target_link_libraries(fuzz_gltf PRIVATE fuzz_scene)

add_executable(fuzz_settings fuzz_settings.cpp ${PBGI_ROOT}/core/render/settings.cpp
               ${PBGI_ROOT}/core/render/settings_table.cpp)

# point_cloud.cpp alone of pointcloud/: glossy_radiance.cpp needs the ray tracer and the BRDF.
file(GLOB PBGI_FUZZ_CLOUD CONFIGURE_DEPENDS ${PBGI_ROOT}/core/octree/*.cpp ${PBGI_ROOT}/core/pointcloud/point_cloud.cpp
     ${PBGI_ROOT}/core/pointcloud/triangle_groups.cpp
     ${PBGI_ROOT}/core/math/vmf.cpp)
add_executable(fuzz_cloud_file fuzz_cloud_file.cpp ${PBGI_ROOT}/server/cloud_file.cpp
               ${PBGI_ROOT}/server/util.cpp ${PBGI_FUZZ_CLOUD})
target_include_directories(fuzz_cloud_file PRIVATE ${PBGI_ROOT}/server)
target_link_libraries(fuzz_cloud_file PRIVATE fuzz_scene crypto)

foreach(t fuzz_gltf fuzz_settings fuzz_cloud_file)
    target_link_options(${t} PRIVATE ${PBGI_FUZZ_FLAGS})
endforeach()
