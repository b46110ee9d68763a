# Benchmark programs (the shell scripts beside them drive the CLI).
add_executable(pbgi_vmf_bench vmf_bench.cpp)
target_link_libraries(pbgi_vmf_bench PRIVATE pbgi::core pbgi_warnings)
add_executable(pbgi_gather_bench gather_bench.cpp)
target_link_libraries(pbgi_gather_bench PRIVATE pbgi::core pbgi_warnings)
