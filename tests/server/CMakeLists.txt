# Integration tests of pbgid: each starts the real daemon on 127.0.0.1 with a free port and a
# temporary data folder and drives it with curl (tests/server/test_pbgid.py).
if(NOT TARGET pbgid)
    return()  # PBGI_BUILD_SERVER=OFF
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# One CTest test per name: server.<prefix><name> runs `<script> ... <name>` against the built
# pbgid and pbgi. Exit code 77 is the harness's skip (a tool missing here, as systemd-analyze).
# PBGI_TEST_TIME_SCALE (tests/CMakeLists.txt) stretches the timeout and the harness's waits.
function(pbgid_script_tests script prefix timeout)
    math(EXPR timeout "${timeout} * ${PBGI_TEST_TIME_SCALE}")
    foreach(name ${ARGN})
        add_test(NAME server.${prefix}${name}
                 COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/${script}
                         --pbgid $<TARGET_FILE:pbgid> --source ${PROJECT_SOURCE_DIR}
                         --client $<TARGET_FILE:pbgi> ${name})
        set_tests_properties(server.${prefix}${name} PROPERTIES TIMEOUT ${timeout} LABELS server
                             SKIP_RETURN_CODE 77
                             ENVIRONMENT PBGI_TEST_TIME_SCALE=${PBGI_TEST_TIME_SCALE})
    endforeach()
endfunction()

set(PBGID_TESTS upload job_states cache_hit single_flight cancel priority render settings_view
    errors limits restart crash_loop metrics openapi systemd client relight bake_progress
    bounded)
pbgid_script_tests(test_pbgid.py "" 300 ${PBGID_TESTS})

# Issue 7's hardening tests (tests/server/test_hardening.py): each injects one kind of fault
# (malformed GLB/glTF, extreme geometry and emission, overload, kill -9, dropped downloads, bad
# cache files) and checks /livez, that nothing accepted was lost, and fds/RSS near baseline.
# The long runs are bench/crash_loop.sh and bench/overload.sh.
set(PBGID_HARDENING_TESTS malformed geometry overload crash dropped_download cache_corruption)
pbgid_script_tests(test_hardening.py "hardening_" 180 ${PBGID_HARDENING_TESTS})

# The rest of issue 7 (tests/server/test_reliability.py): slow-header clients, wrk against /livez
# while renders run, a second daemon on the same port, a full disk (a tmpfs data folder, root
# only) and cache files with huge declared lengths. Exit code 77 (no root, no mount, no wrk) is a
# skip, with the reason in the output.
set(PBGID_RELIABILITY_TESTS slow_headers livez_load port_exclusive disk_full cache_lengths)
pbgid_script_tests(test_reliability.py "reliability_" 300 ${PBGID_RELIABILITY_TESTS})
# disk_full mounts over its own data folder; run it alone so no other test sees the full disk's
# slowdowns (it is also the only test that needs root).
set_tests_properties(server.reliability_disk_full PROPERTIES RUN_SERIAL ON)

# Issue 18 (tests/server/test_attack.py): the Host check against DNS rebinding, the bearer scheme
# and file modes, strict JSON and framing, output and scene checksums, size flags, idempotency
# keys reused with another request, submit racing scene delete and eviction, jobs recorded after
# a full disk (a tmpfs, root only), and the per-job work, memory and time limits.
set(PBGID_ATTACK_TESTS host_check auth strict_json output_checksum scene_rehash bad_sizes
    idempotency_mismatch submit_delete_race disk_full_requeue job_budget event_streams)
pbgid_script_tests(test_attack.py "attack_" 300 ${PBGID_ATTACK_TESTS})
set_tests_properties(server.attack_disk_full_requeue PROPERTIES RUN_SERIAL ON)

# Issue 14's HTTP conventions (tests/server/test_http.py): `where` in every error, 405 with
# Allow, ETag/If-None-Match on scenes, outputs and the spec, Range on outputs, integer counts and
# typed settings in job views, GET /v1/openapi.yaml.
set(PBGID_HTTP_TESTS errors etag_range job_json openapi_served jobs_cursor)
pbgid_script_tests(test_http.py "http_" 300 ${PBGID_HTTP_TESTS})

# Issue 18 item 1 (tests/server/test_connections.py): the event transport holds 300 slow clients
# and 200 event streams with /livez answering and no thread each, cuts a head or body that
# dribbles past its deadline with 408, and refuses a client's connections over its cap. The
# 2,000 + 1,000 run is tests/server/bench_connections.py (docs/reliability.md, Connections).
set(PBGID_CONNECTIONS_TESTS slow_and_streams head_deadline per_client_cap counters)
pbgid_script_tests(test_connections.py "connections_" 300 ${PBGID_CONNECTIONS_TESTS})

# Issue 14's metrics and logs (tests/server/test_observability.py): process_* against /proc,
# pbgid_build_info against the source tree, the per-route request histogram counting exactly the
# requests made, render buckets past 300 s, JSON log fields and one access line per request.
set(PBGID_OBSERVABILITY_TESTS process build_info request_histogram json_logs)
pbgid_script_tests(test_observability.py "observability_" 120 ${PBGID_OBSERVABILITY_TESTS})
