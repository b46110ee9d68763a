# pbgi::store: the lit-cloud files pbgid's cache and `pbgi render --cache-dir` share (issue 17):
# the file format, the cache keys, durable writes and the lock that lets one process bake a cloud
# while the others wait and read the file. The format and file helpers stay in server/ (the fuzz
# project and the server tests name them there); this library compiles them once for both.
find_package(OpenSSL REQUIRED)
add_library(pbgi_store STATIC cloud_dir.cpp file_lock.cpp ${PROJECT_SOURCE_DIR}/server/util.cpp
                              ${PROJECT_SOURCE_DIR}/server/cloud_file.cpp)
add_library(pbgi::store ALIAS pbgi_store)
target_include_directories(pbgi_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/server)
target_compile_definitions(pbgi_store PUBLIC PBGI_VERSION="${PROJECT_VERSION}")
target_link_libraries(pbgi_store PUBLIC pbgi::core nlohmann_json::nlohmann_json OpenSSL::Crypto
                      PRIVATE pbgi_warnings)
