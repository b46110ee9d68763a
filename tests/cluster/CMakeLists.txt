# Issue 17's cluster tests (tests/cluster/test_cluster.py, label `cluster`): a real PostgreSQL 15
# started in a temporary folder, real pbgid nodes sharing it and one folder, on 127.0.0.1. Exit
# code 77 (no PostgreSQL 15 installed) is a skip.
if(NOT TARGET pbgid)
    return()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
foreach(name farm_cache shared_dir three_nodes kill9 sigstop pg_restart start_before_pg remote_events shared_outputs)
    add_test(NAME cluster.${name}
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_cluster.py
                     --pbgid $<TARGET_FILE:pbgid> --source ${PROJECT_SOURCE_DIR}
                     --client $<TARGET_FILE:pbgi> ${name})
    set_tests_properties(cluster.${name} PROPERTIES TIMEOUT 240 LABELS cluster
                         SKIP_RETURN_CODE 77)
endforeach()
