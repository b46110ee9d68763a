cmake_minimum_required(VERSION 3.25)
project(pbgi VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PBGI_BUILD_TESTS "Build the test suite" ON)
option(PBGI_BUILD_SERVER "Build the pbgid daemon" ON)
option(PBGI_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

# Warnings live in one interface target that every pbgi target links.
add_library(pbgi_warnings INTERFACE)
target_compile_options(pbgi_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)
if(PBGI_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                        -fno-sanitize-recover=undefined)
    add_link_options(-fsanitize=address,undefined)
endif()

find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(glm REQUIRED)
# EXR through OpenEXR itself, not OpenImageIO: Debian's OIIO links ~260 shared libraries
# (OpenCV, ffmpeg, GDAL, ...), 0.3 s of CPU at every process start.
find_package(OpenEXR 3 REQUIRED CONFIG)
find_package(ZLIB REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

include(GNUInstallDirs)
# systemd reads units from <prefix>/lib/systemd/system for /usr and /usr/local alike (no lib64).
set(PBGI_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING
    "where `cmake --install` puts pbgid.service, relative to the prefix")

add_subdirectory(core)
add_subdirectory(json)
add_subdirectory(store)  # cloud files shared by client and daemon (issue 17)
add_subdirectory(client)
if(PBGI_BUILD_SERVER)
    add_subdirectory(server)
endif()
if(PBGI_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
include(deploy/install.cmake)  # the unit and the docs; the binaries install from their folders
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
    add_subdirectory(bench)
endif()
