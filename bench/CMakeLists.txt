# Benchmark programs (the shell scripts beside them drive the CLI).
add_executable(pbgi_vmf_bench vmf_bench.cpp)
target_link_libraries(pbgi_vmf_bench PRIVATE pbgi::core pbgi_warnings)
add_executable(pbgi_encode_bench encode_bench.cpp)
target_link_libraries(pbgi_encode_bench PRIVATE pbgi::core pbgi_warnings)
add_executable(pbgi_gather_bench gather_bench.cpp)
target_link_libraries(pbgi_gather_bench PRIVATE pbgi::core pbgi_warnings)

# The glossy-receiver figures of docs/materials.md (formerly [.measure] tests).
add_executable(pbgi_glossy_measure glossy_measure.cpp
               ${PROJECT_SOURCE_DIR}/tests/support/scenes.cpp
               ${PROJECT_SOURCE_DIR}/tests/support/crop_metrics.cpp)
target_include_directories(pbgi_glossy_measure PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(pbgi_glossy_measure PRIVATE pbgi::core pbgi_warnings)
