#include "mesh_io.hpp"

#include <algorithm>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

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

// Walks the node tree so that node transforms (glTF/DAE scene graphs) are applied. Every
// index is checked: a corrupt file must be reported, not read out of bounds.
void collect(const std::string& path, const aiScene* scene, const aiNode* node,
             const aiMatrix4x4& parent, Mesh& out, int depth = 0) {
    if (depth > 1000) throw Error(kBadMesh, "mesh file '" + path + "' is corrupt: its node tree is deeper than 1000");
    const aiMatrix4x4 world = parent * node->mTransformation;
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
        if (node->mMeshes[m] >= scene->mNumMeshes)
            throw Error(kBadMesh, "mesh file '" + path + "' is corrupt: a node refers to mesh " +
                                      std::to_string(node->mMeshes[m]) + " of " + std::to_string(scene->mNumMeshes));
        const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
        if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
        if (out.vertices.size() + mesh->mNumVertices > size_t(std::numeric_limits<int>::max()))
            throw Error(kBadMesh, "mesh file '" + path + "' has more than 2^31 vertices");
        const int offset = int(out.vertices.size());
        for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
            const aiVector3D p = world * mesh->mVertices[v];
            out.vertices.emplace_back(p.x, p.y, p.z);
        }
        for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
            const aiFace& face = mesh->mFaces[f];
            if (face.mNumIndices != 3) continue;  // points and lines left by SortByPType
            for (int k = 0; k < 3; ++k)
                if (face.mIndices[k] >= mesh->mNumVertices)
                    throw Error(kBadMesh, "mesh file '" + path + "' is corrupt: face " + std::to_string(f) +
                                              " uses vertex " + std::to_string(face.mIndices[k]) + " of " +
                                              std::to_string(mesh->mNumVertices));
            out.triangles.emplace_back(offset + int(face.mIndices[0]), offset + int(face.mIndices[1]),
                                       offset + int(face.mIndices[2]));
        }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c)
        collect(path, scene, node->mChildren[c], world, out, depth + 1);
}

std::string read_head(const std::string& path, size_t bytes) {
    std::ifstream file(path, std::ios::binary);
    std::string head(bytes, '\0');
    file.read(head.data(), std::streamsize(head.size()));
    head.resize(size_t(file.gcount()));
    return head;
}

// Parses a non-negative decimal count; false for anything else (assimp then judges the file).
bool parse_count(const std::string& token, uint64_t& out) {
    if (token.empty() || token.size() > 19) return false;
    for (char c : token)
        if (c < '0' || c > '9') return false;
    out = std::stoull(token);
    return true;
}

[[noreturn]] void lying_count(const std::string& path, const std::string& what, uint64_t count,
                              uint64_t data_bytes) {
    throw Error(kBadMesh, "mesh file '" + path + "' is corrupt: its header declares " + std::to_string(count) +
                              " " + what + ", more than its " + std::to_string(data_bytes) +
                              " bytes of data can hold");
}

// assimp 5.2 loops forever on a PLY header that never reaches end_header, and allocates
// what the header's element counts say before reading the data: both are checked here,
// before assimp sees the file. Each element takes at least one byte per property in ASCII
// and the size of its scalars (and list counts) in binary.
void check_ply_header(const std::string& path, uint64_t file_size) {
    const std::string head = read_head(path, 64 * 1024);
    const size_t end = head.find("end_header");
    if (end == std::string::npos)
        throw Error(kBadMesh, "mesh file '" + path + "' is corrupt: its PLY header has no end_header line");
    const size_t header_bytes = std::min(head.size(), head.find('\n', end) == std::string::npos
                                                           ? head.size() : head.find('\n', end) + 1);
    const uint64_t data_bytes = file_size > header_bytes ? file_size - header_bytes : 0;
    std::istringstream lines(head.substr(0, end));
    std::string line;
    bool binary = false;
    struct Element { std::string name; uint64_t count; uint64_t min_bytes; };
    std::vector<Element> elements;
    auto scalar_size = [](const std::string& t) -> uint64_t {
        if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
        if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
        if (t == "double" || t == "float64") return 8;
        return 4;  // int, uint, float, int32, uint32, float32 (and unknown: assimp rejects it)
    };
    while (std::getline(lines, line)) {
        std::istringstream words(line);
        std::string keyword;
        words >> keyword;
        if (keyword == "format") {
            std::string kind;
            words >> kind;
            binary = kind.rfind("binary", 0) == 0;
        } else if (keyword == "element") {
            std::string name, count;
            words >> name >> count;
            uint64_t n = 0;
            if (parse_count(count, n)) elements.push_back({name, n, 0});
            else elements.push_back({name, 0, 0});
        } else if (keyword == "property" && !elements.empty()) {
            std::string type, count_type;
            words >> type;
            if (type == "list") {
                words >> count_type;
                elements.back().min_bytes += binary ? scalar_size(count_type) : 1;
            } else {
                elements.back().min_bytes += binary ? scalar_size(type) : 1;
            }
        }
    }
    uint64_t needed = 0;
    for (const Element& e : elements) {
        const uint64_t per = std::max<uint64_t>(1, e.min_bytes);
        if (e.count > data_bytes / per || needed + e.count * per > data_bytes)
            lying_count(path, "'" + e.name + "' elements", e.count, data_bytes);
        needed += e.count * per;
    }
}

// assimp's OFF reader reserves what the counts line says ("nv nf ne"): a 60-byte file
// claiming 10^9 vertices took 21.8 GB. A vertex line takes at least 5 bytes ("0 0 0"),
// a face at least 2.
void check_off_header(const std::string& path, uint64_t file_size) {
    std::istringstream text(read_head(path, 4096));
    std::vector<std::string> tokens;
    std::string line;
    while (tokens.size() < 4 && std::getline(text, line)) {
        const size_t hash = line.find('#');
        if (hash != std::string::npos) line.resize(hash);
        std::istringstream words(line);
        for (std::string w; tokens.size() < 4 && words >> w;) tokens.push_back(w);
    }
    if (tokens.size() < 3) return;
    size_t first = 0;
    if (tokens[0].find("OFF") != std::string::npos) first = 1;
    if (tokens.size() < first + 2) return;
    uint64_t nv = 0, nf = 0;
    if (!parse_count(tokens[first], nv) || !parse_count(tokens[first + 1], nf)) return;
    if (nv > file_size / 5) lying_count(path, "vertices", nv, file_size);
    if (nf > file_size / 2 || 5 * nv + 2 * nf > file_size) lying_count(path, "faces", nf, file_size);
}

std::string format_metres(double v) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.3g", v);
    return buf;
}

}  // namespace

Mesh load_mesh_file(const std::string& path, double scale, double normalize_size,
                    std::vector<std::string>* warnings) {
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);  // a symlink loop is an error here, not a throw
    if (ec && ec != std::errc::no_such_file_or_directory)
        throw Error(kIo, "mesh file '" + path + "' cannot be read: " + ec.message());
    if (!std::filesystem::is_regular_file(status))
        throw Error(kIo, "mesh file '" + path + "' does not exist or is not a regular file");
    const uint64_t file_size = std::filesystem::file_size(path, ec);
    if (ec) throw Error(kIo, "mesh file '" + path + "' cannot be read: " + ec.message());
    if (!std::ifstream(path, std::ios::binary))
        throw Error(kIo, "mesh file '" + path + "' cannot be opened for reading");
    if (file_size == 0) throw Error(kBadMesh, "mesh file '" + path + "' is empty (0 bytes)");
    const std::string extension = lower_extension(path);
    if (extension == ".ply") check_ply_header(path, file_size);
    if (extension == ".off") check_off_header(path, file_size);
    Assimp::Importer importer;
    // Welding identical positions restores the topology that STL and some OBJ
    // files lose; normals, UVs and colours would keep split vertices apart, so
    // they are removed first (the renderer uses geometric normals anyway).
    importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                                            aiComponent_COLORS | aiComponent_TEXCOORDS);
    // ValidateDataStructure runs before the other steps: a face index past the vertices
    // (PLY `3 0 1 77777`) is refused there instead of crashing JoinIdenticalVertices.
    const unsigned flags = aiProcess_ValidateDataStructure | aiProcess_RemoveComponent | aiProcess_Triangulate |
                           aiProcess_JoinIdenticalVertices | aiProcess_SortByPType | aiProcess_FindInvalidData;
    const aiScene* scene = importer.ReadFile(path, flags);
    if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
        const std::string reason = importer.GetErrorString();
        throw Error(kBadMesh, "mesh file '" + path + "' is corrupt or not a mesh assimp can read: " +
                                  (reason.empty() ? std::string("assimp gave no reason") : reason));
    }
    Mesh mesh;
    collect(path, scene, scene->mRootNode, aiMatrix4x4(), mesh);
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
                                  format_number(largest) + " m after scaling (need > 0.1 mm)");
    double factor = scale;
    if (normalize_size > 0) factor *= normalize_size / largest;
    const double size = double(box.sizes().maxCoeff()) * factor;
    // ODE aborts the process on a 1e25 m cube and fails from 500 m on: nothing comes of it.
    if (!(size <= kMaxMeshSize))
        throw Error(kBadMesh, "mesh file '" + path + "' is " + format_metres(size) + " m across after mesh_scale = " +
                                  format_number(scale) + ": more than " + format_metres(kMaxMeshSize) +
                                  " m (are its units mm? set mesh_scale = 0.001, or mesh_normalize_size)");
    mesh.transform(Eigen::Affine3d(Eigen::Scaling(factor)));
    if (warnings) {
        const double thinnest = double(box.sizes().minCoeff()) * factor;
        if (size > kWarnMeshSize)
            warnings->push_back("mesh file '" + path + "' is " + format_metres(size) + " m across after mesh_scale = " +
                                format_number(scale) + ": its units are probably not metres (set mesh_scale, "
                                "e.g. 0.001 for mm, or mesh_normalize_size)");
        if (thinnest < 1e-4)
            warnings->push_back("mesh file '" + path + "' is flat (" + format_metres(thinnest) +
                                " m thick): a sheet without thickness gets no grasps");
    }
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
        if (std::find(known.begin(), known.end(), lower_extension(entry.path())) == known.end()) continue;
        std::error_code entry_ec;  // a symlink loop or a dangling link: named, not thrown
        const bool regular = entry.is_regular_file(entry_ec);
        if (entry_ec && entry_ec != std::errc::no_such_file_or_directory)
            throw Error(kIo, "mesh file '" + entry.path().string() + "' cannot be read: " + entry_ec.message());
        if (regular) files.push_back(entry.path().string());
    }
    if (ec) throw Error(kIo, "cannot read mesh_dir '" + dir + "': " + ec.message());
    if (files.empty())
        throw Error(kIo, "mesh_dir '" + dir + "' contains no mesh file (looked for .obj .stl .ply "
                         ".gltf .glb .dae .off .fbx)");
    std::sort(files.begin(), files.end());
    return files;
}

}  // namespace sgg::detail
