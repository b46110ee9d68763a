# The browser dashboard (issue 15): server/dashboard/*.{html,css,js} compiled into pbgid as byte
# arrays (embed.cmake), so the binary serves it with no files beside it; included from
# server/CMakeLists.txt after the pbgid_server target. The previews and compare routes read EXR
# layers, hence OpenEXR (core links it privately; found at the top level).
set(PBGI_DASHBOARD_DIR ${CMAKE_CURRENT_SOURCE_DIR}/dashboard)
file(GLOB PBGI_DASHBOARD_FILES CONFIGURE_DEPENDS RELATIVE ${PBGI_DASHBOARD_DIR}
     ${PBGI_DASHBOARD_DIR}/*.html ${PBGI_DASHBOARD_DIR}/*.css ${PBGI_DASHBOARD_DIR}/*.js
     ${PBGI_DASHBOARD_DIR}/*.svg)
set(PBGI_DASHBOARD_DEPS ${PBGI_DASHBOARD_FILES})
list(TRANSFORM PBGI_DASHBOARD_DEPS PREPEND ${PBGI_DASHBOARD_DIR}/)
string(REPLACE ";" "|" PBGI_DASHBOARD_LIST "${PBGI_DASHBOARD_FILES}")
set(PBGI_DASHBOARD_CPP ${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.cpp)
add_custom_command(
    OUTPUT ${PBGI_DASHBOARD_CPP}
    COMMAND ${CMAKE_COMMAND} -DOUT=${PBGI_DASHBOARD_CPP} -DSRC=${PBGI_DASHBOARD_DIR}
            -DFILES=${PBGI_DASHBOARD_LIST} -P ${PBGI_DASHBOARD_DIR}/embed.cmake
    DEPENDS ${PBGI_DASHBOARD_DEPS} ${PBGI_DASHBOARD_DIR}/embed.cmake
    COMMENT "Embedding the dashboard (${PBGI_DASHBOARD_DIR})"
    VERBATIM)
target_sources(pbgid_server PRIVATE ${PBGI_DASHBOARD_CPP})
target_link_libraries(pbgid_server PRIVATE OpenEXR::OpenEXR)
