#pragma once
/// Packs a .gltf whose buffers and images are separate files into one GLB, so `submit` uploads
/// what `render` reads (the daemon accepts only self-contained scenes). The JSON is kept as it
/// is but for the buffers, the bufferViews' offsets and the images' sources.
#include <string>

namespace pbgi {

/// The bytes to upload for the scene file at `path`: a GLB or a .gltf whose every URI is a data
/// URI unchanged, otherwise the .gltf packed into a GLB (external and data-URI buffers into the
/// binary chunk, external images into bufferViews). External URIs resolve in the file's folder
/// only (no absolute paths, no `..`), as the loader does. Throws InvalidScene naming the glTF
/// path (`buffers[1].uri`).
std::string scene_upload_bytes(const std::string& path, bool* packed = nullptr);

}  // namespace pbgi
