// Mesh files loaded with assimp (OBJ, STL, PLY, glTF/GLB, DAE and whatever else
// assimp reads), converted to metres and optionally normalised in size.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.hpp"

namespace sgg::detail {

// Extensions accepted when scanning a directory (lower case, with the dot).
const std::vector<std::string>& mesh_file_extensions();

// Loads all meshes of a file merged into one, scaled by `scale` (file units to
// metres), then, if normalize_size > 0, uniformly rescaled so the largest
// bounding-box side equals normalize_size; finally centred on its volume
// centroid (bounding-box centre when the mesh is not closed).
// Throws Error(kIo) for a file that is missing or cannot be opened, Error(kBadMesh) for
// content that is corrupt (empty, unparsable, lying element counts, bad indices, NaN or
// infinite coordinates), has no triangle, is degenerate (zero size) or absurdly large
// (more than kMaxMeshSize after scaling); messages name the file. A mesh that loads but is
// suspicious (larger than kWarnMeshSize: units probably not metres; flat) adds a line to
// *warnings when warnings is not NULL.
constexpr double kMaxMeshSize = 100.0;  // metres
constexpr double kWarnMeshSize = 2.0;   // metres: larger than the largest bin
Mesh load_mesh_file(const std::string& path, double scale, double normalize_size,
                    std::vector<std::string>* warnings = nullptr);

// Sorted list of the mesh files directly inside `dir` (sorted by name, so the
// index of a file is stable). Throws Error(kIo) if the directory is missing or
// holds no mesh file.
std::vector<std::string> list_mesh_files(const std::string& dir);

}  // namespace sgg::detail
