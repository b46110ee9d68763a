# pbgi::core: the renderer. No HTTP and no JSON dependency.
file(GLOB_RECURSE PBGI_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(pbgi_core STATIC ${PBGI_CORE_SOURCES})
add_library(pbgi::core ALIAS pbgi_core)
target_include_directories(pbgi_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(pbgi_core PUBLIC GLM_FORCE_XYZW_ONLY)
target_link_libraries(pbgi_core
    PUBLIC glm::glm
    PRIVATE pbgi_warnings embree TBB::tbb OpenEXR::OpenEXR ZLIB::ZLIB TinyGLTF::TinyGLTF stb)
