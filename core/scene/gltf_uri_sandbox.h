#pragma once
/// The glTF loader's sandbox for external URIs (buffers and images). tinygltf's default file
/// callbacks open absolute and `../` paths and search the working directory; these resolve a
/// relative URI inside the scene file's folder only (symlinks resolved, so a link cannot lead
/// out), within a byte budget, and record each refusal so the error can name the URI and why.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace pbgi::gltf {

/// A URI the sandbox refused, and why.
struct Refusal {
    std::string uri, reason;
};

/// One load's file access: tinygltf's FsCallbacks user data.
struct FileAccess {
    bool allow_external = false;  // false for memory loads: data URIs and the GLB BIN chunk only
    std::filesystem::path root;   // canonical folder of the scene file
    uint64_t budget = 0;          // bytes that external files may still add
    std::vector<Refusal> refused;
    std::map<std::string, std::string> uri_of_path;  // resolved path -> URI, for messages
};

/// `s` with its %XX escapes decoded once.
std::string percent_decode(const std::string& s);

/// tinygltf FsCallbacks::ExpandFilePath: the resolved path of a URI inside the folder, or "" (and
/// a Refusal) when the URI is refused. `user` is the FileAccess.
std::string expand_file_path(const std::string& joined, void* user);
/// tinygltf FsCallbacks::FileExists: only paths expand_file_path resolved.
bool file_exists(const std::string& path, void* user);
/// tinygltf FsCallbacks::ReadWholeFile: reads a resolved path within the remaining budget.
bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                     void* user);
/// tinygltf FsCallbacks::WriteWholeFile: always refuses.
bool write_whole_file(std::string* err, const std::string&, const std::vector<unsigned char>&,
                      void*);

}  // namespace pbgi::gltf
