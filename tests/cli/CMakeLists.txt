# The pbgi command line as a user runs it (tests/cli/test_cli.py): --help and --version exit 0,
# every usage error and bad input exits 2 with one message on stderr, and a render reads back;
# with pbgid built, the server subcommands against a real daemon.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(PBGI_CLI_TESTS version usage_errors bad_input render_compare output_checks shared_flags
    progress pack_errors)
set(PBGI_CLI_DAEMON_ARGS)
if(TARGET pbgid)
    list(APPEND PBGI_CLI_TESTS daemon)
    set(PBGI_CLI_DAEMON_ARGS --pbgid $<TARGET_FILE:pbgid>)
endif()
foreach(name ${PBGI_CLI_TESTS})
    add_test(NAME cli.${name}
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py
                     --pbgi $<TARGET_FILE:pbgi> --source ${PROJECT_SOURCE_DIR}
                     --version ${PROJECT_VERSION} ${PBGI_CLI_DAEMON_ARGS} ${name})
    set_tests_properties(cli.${name} PROPERTIES TIMEOUT 120 LABELS cli)
endforeach()
