#include "mesh_io.hpp"

#include <algorithm>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "error.hpp"

namespace sgg::detail {

const std::vector<std::string>& mesh_file_extensions() {
    static const std::vector<std::string> extensions = {".obj", ".stl", ".ply", ".gltf",
                                                        ".glb", ".dae", ".off", ".fbx"};
    return extensions;
}

namespace {

std::string lower_extension(const std::filesystem::path& p) {
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

// Walks the node tree so that node transforms (glTF/DAE scene graphs) are applied.
void collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, Mesh& out) {
    const aiMatrix4x4 world = parent * node->mTransformation;
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
        const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
        if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
        const int offset = int(out.vertices.size());
        for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
            const aiVector3D p = world * mesh->mVertices[v];
            out.vertices.emplace_back(p.x, p.y, p.z);
        }
        for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
            const aiFace& face = mesh->mFaces[f];
            if (face.mNumIndices != 3) continue;  // points and lines left by SortByPType
            out.triangles.emplace_back(offset + int(face.mIndices[0]), offset + int(face.mIndices[1]),
                                       offset + int(face.mIndices[2]));
        }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) collect(scene, node->mChildren[c], world, out);
}

// assimp 5.2 loops forever on a PLY header that never reaches end_header, so
// such a file is rejected before assimp sees it.
void check_ply_header(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    std::string head(64 * 1024, '\0');
    file.read(head.data(), std::streamsize(head.size()));
    head.resize(size_t(file.gcount()));
    if (head.find("end_header") == std::string::npos)
        throw Error(kBadMesh, "mesh file '" + path + "' is corrupt: its PLY header has no end_header line");
}

}  // namespace

Mesh load_mesh_file(const std::string& path, double scale, double normalize_size) {
    if (!std::filesystem::is_regular_file(path))
        throw Error(kIo, "mesh file '" + path + "' does not exist or is not a regular file");
    if (lower_extension(path) == ".ply") check_ply_header(path);
    Assimp::Importer importer;
    // Welding identical positions restores the topology that STL and some OBJ
    // files lose; normals, UVs and colours would keep split vertices apart, so
    // they are removed first (the renderer uses geometric normals anyway).
    importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                                            aiComponent_COLORS | aiComponent_TEXCOORDS);
    const unsigned flags = aiProcess_RemoveComponent | aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                           aiProcess_SortByPType | aiProcess_FindInvalidData;
    const aiScene* scene = importer.ReadFile(path, flags);
    if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE))
        throw Error(kIo, "cannot load mesh file '" + path + "': " + importer.GetErrorString());
    Mesh mesh;
    collect(scene, scene->mRootNode, aiMatrix4x4(), mesh);
    for (const auto& v : mesh.vertices)
        if (!v.allFinite())
            throw Error(kBadMesh, "mesh file '" + path + "' has a non-finite vertex coordinate");
    remove_degenerate(mesh);
    if (mesh.empty())
        throw Error(kBadMesh, "mesh file '" + path + "' contains no non-degenerate triangle");
    const Eigen::AlignedBox3f box = mesh.bounds();
    const double largest = double(box.sizes().maxCoeff()) * scale;
    if (!(largest > 1e-4))
        throw Error(kBadMesh, "mesh file '" + path + "' is degenerate: largest dimension " +
                                  std::to_string(largest) + " m after scaling (need > 0.1 mm)");
    double factor = scale;
    if (normalize_size > 0) factor *= normalize_size / largest;
    mesh.transform(Eigen::Affine3d(Eigen::Scaling(factor)));
    const bool closed = check_mesh(mesh).closed && std::abs(mesh.signed_volume()) > 0;
    if (closed && mesh.signed_volume() < 0)  // inside-out file: flip to outward normals
        for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
    const Vec3d centre = closed ? mesh.volume_centroid() : mesh.bounds().center().cast<double>();
    mesh.transform(Eigen::Affine3d(Eigen::Translation3d(-centre)));
    return mesh;
}

std::vector<std::string> list_mesh_files(const std::string& dir) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec))
        throw Error(kIo, "mesh_dir '" + dir + "' does not exist or is not a directory");
    std::vector<std::string> files;
    const auto& known = mesh_file_extensions();
    for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
        if (!entry.is_regular_file()) continue;
        if (std::find(known.begin(), known.end(), lower_extension(entry.path())) != known.end())
            files.push_back(entry.path().string());
    }
    if (ec) throw Error(kIo, "cannot read mesh_dir '" + dir + "': " + ec.message());
    if (files.empty())
        throw Error(kIo, "mesh_dir '" + dir + "' contains no mesh file (looked for .obj .stl .ply "
                         ".gltf .glb .dae .off .fbx)");
    std::sort(files.begin(), files.end());
    return files;
}

}  // namespace sgg::detail
