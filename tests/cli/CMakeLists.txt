# The pbgi command line as a user runs it (tests/cli/test_cli.py): --help and --version exit 0,
# every usage error and bad input exits 2 with one message on stderr, and a render reads back.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(PBGI_CLI_TESTS version usage_errors bad_input render_compare output_checks shared_flags
    progress)
foreach(name ${PBGI_CLI_TESTS})
    add_test(NAME cli.${name}
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py
                     --pbgi $<TARGET_FILE:pbgi> --source ${PROJECT_SOURCE_DIR}
                     --version ${PROJECT_VERSION} ${name})
    set_tests_properties(cli.${name} PROPERTIES TIMEOUT 120 LABELS cli)
endforeach()
