#pragma once
/// Canonical bytes of the two halves of a scene that Step I depends on, for cache keys. The
/// geometry half (positions, normals, uvs, triangles, materials without emission, the textures
/// they sample) fixes surfel placement and the octree's shape; the lighting half (punctual lights,
/// emissive factors and textures) fixes only the radiance on that shape. The host hashes the
/// bytes (the daemon with SHA-256); core stays free of any hash library.
#include <cstddef>
#include <functional>

#include "scene/scene.h"

namespace pbgi {

/// Receives canonical bytes in order; called many times per scene.
using ByteSink = std::function<void(const void* data, size_t size)>;

/// Writes the geometry half: everything place_surfels and Octree::build read, and nothing of
/// lights or emission. Names, cameras and warnings are left out.
void write_geometry_bytes(const Scene& scene, const ByteSink& sink);

/// Writes the lighting half: punctual lights, each material's emissive factor and the emissive
/// textures. Only meaningful together with the geometry half (it names materials by index).
void write_lighting_bytes(const Scene& scene, const ByteSink& sink);

}  // namespace pbgi
