# `cmake --install` into a temporary prefix (tests/install/test_install.sh): the binaries run
# from there, the systemd unit names the prefix, the README's linked docs are all installed.
if(TARGET pbgid)
    add_test(NAME install.prefix
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_install.sh ${PROJECT_BINARY_DIR}
                     ${PROJECT_SOURCE_DIR} ${PROJECT_VERSION})
    set_tests_properties(install.prefix PROPERTIES TIMEOUT 120 LABELS install)
endif()
# deploy/install-deps.sh --run names exactly the packages of the libraries the binaries load.
if(TARGET pbgid)
    add_test(NAME install.run_deps
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_run_deps.sh ${PROJECT_SOURCE_DIR}
                     $<TARGET_FILE:pbgi> $<TARGET_FILE:pbgid>)
    set_tests_properties(install.run_deps PROPERTIES TIMEOUT 60 LABELS install)
endif()
