// Mesh files loaded with assimp (OBJ, STL, PLY, glTF/GLB, DAE and whatever else
// assimp reads), converted to metres and optionally normalised in size.
#pragma once

#include <string>
#include <vector>

#include "mesh.hpp"

namespace sgg::detail {

// Extensions accepted when scanning a directory (lower case, with the dot).
const std::vector<std::string>& mesh_file_extensions();

// Loads all meshes of a file merged into one, scaled by `scale` (file units to
// metres), then, if normalize_size > 0, uniformly rescaled so the largest
// bounding-box side equals normalize_size; finally centred on its volume
// centroid (bounding-box centre when the mesh is not closed).
// Throws Error(kIo) for an unreadable file, Error(kBadMesh) for a file without
// triangles or with a degenerate (zero-size) mesh; messages name the file.
Mesh load_mesh_file(const std::string& path, double scale, double normalize_size);

// Sorted list of the mesh files directly inside `dir` (sorted by name, so the
// index of a file is stable). Throws Error(kIo) if the directory is missing or
// holds no mesh file.
std::vector<std::string> list_mesh_files(const std::string& dir);

}  // namespace sgg::detail
