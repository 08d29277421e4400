#include "scene/mesh_io.hpp"

#include <algorithm>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include "core/error.hpp"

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

// assimp 5.2 loops forever on a PLY header that never reaches end_header, allocates what
// the header's element counts say before reading the data, and aborts the process (an
// ai_assert in TriangulateProcess) on a body shorter than its header declares. So the
// header is parsed and the body walked, element by element, before assimp sees the file:
// every declared element must be there.
void check_ply(const std::string& path, uint64_t file_size) {
    const std::string head = read_head(path, 64 * 1024);
    const size_t end = head.find("end_header");
    if (end == std::string::npos)
        throw Error(kBadMesh, "mesh file '" + path + "' is corrupt: its PLY header has no end_header line");
    const size_t newline = head.find('\n', end);
    const size_t header_bytes = newline == std::string::npos ? head.size() : newline + 1;
    const uint64_t data_bytes = file_size > header_bytes ? file_size - header_bytes : 0;
    std::istringstream lines(head.substr(0, end));
    std::string line;
    enum Format { kAscii, kLittle, kBig } format = kAscii;
    struct Property { bool list; int count_size; bool count_signed; int item_size; };
    struct Element { std::string name; uint64_t count; std::vector<Property> properties; };
    std::vector<Element> elements;
    auto scalar_size = [](const std::string& t) -> int {
        if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
        if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
        if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
        if (t == "double" || t == "float64") return 8;
        return 0;
    };
    auto corrupt = [&](const std::string& why) {
        throw Error(kBadMesh, "mesh file '" + path + "' is corrupt: " + why);
    };
    while (std::getline(lines, line)) {
        std::istringstream words(line);
        std::string keyword;
        words >> keyword;
        if (keyword == "format") {
            std::string kind;
            words >> kind;
            format = kind == "binary_little_endian" ? kLittle : kind == "binary_big_endian" ? kBig : kAscii;
        } else if (keyword == "element") {
            std::string name, count;
            words >> name >> count;
            uint64_t n = 0;
            if (!parse_count(count, n)) corrupt("its PLY element '" + name + "' has no valid count");
            elements.push_back({name, n, {}});
        } else if (keyword == "property") {
            if (elements.empty()) corrupt("its PLY header has a property before any element");
            std::string type, count_type, item_type;
            words >> type;
            if (type == "list") {
                words >> count_type >> item_type;
                const int cs = scalar_size(count_type), is = scalar_size(item_type);
                if (cs == 0 || is == 0 || cs == 8) corrupt("its PLY header has a list of an unknown type");
                elements.back().properties.push_back(
                    {true, cs, count_type[0] != 'u', is});
            } else {
                const int size = scalar_size(type);
                if (size == 0) corrupt("its PLY header has a property of unknown type '" + type + "'");
                elements.back().properties.push_back({false, 0, false, size});
            }
        }
    }
    // Each element takes at least one byte per property (ASCII) or its scalars' sizes.
    uint64_t needed = 0;
    for (const Element& e : elements) {
        uint64_t per = 0;
        for (const Property& p : e.properties) per += format == kAscii ? 1 : uint64_t(p.list ? p.count_size : p.item_size);
        per = std::max<uint64_t>(1, per);
        if (e.count > data_bytes / per || needed + e.count * per > data_bytes)
            lying_count(path, "'" + e.name + "' elements", e.count, data_bytes);
        needed += e.count * per;
    }
    // Walk the body (bounded by the file size just checked).
    std::ifstream file(path, std::ios::binary);
    file.seekg(std::streamoff(header_bytes));
    std::string body(size_t(data_bytes), '\0');
    file.read(body.data(), std::streamsize(body.size()));
    body.resize(size_t(file.gcount()));
    size_t at = 0;
    auto missing = [&](const Element& e, uint64_t k) {
        corrupt("its PLY body ends in '" + e.name + "' element " + std::to_string(k) + " of " +
                std::to_string(e.count) + " (truncated, or its header lies)");
    };
    auto token = [&](std::string& out) {  // ASCII: the next whitespace-separated token
        while (at < body.size() && std::isspace(static_cast<unsigned char>(body[at]))) ++at;
        const size_t start = at;
        while (at < body.size() && !std::isspace(static_cast<unsigned char>(body[at]))) ++at;
        out.assign(body, start, at - start);
        return at > start;
    };
    auto read_count = [&](const Property& p, int64_t& out) {  // binary list count
        if (at + size_t(p.count_size) > body.size()) return false;
        uint64_t v = 0;
        for (int b = 0; b < p.count_size; ++b) {
            const uint64_t byte = static_cast<unsigned char>(body[at + size_t(format == kBig ? b : p.count_size - 1 - b)]);
            v = (v << 8) | byte;
        }
        at += size_t(p.count_size);
        if (p.count_signed && (v >> (8 * p.count_size - 1)))
            out = int64_t(v) - (int64_t(1) << (8 * p.count_size));
        else
            out = int64_t(v);
        return true;
    };
    std::string t;
    for (const Element& e : elements)
        for (uint64_t k = 0; k < e.count; ++k)
            for (const Property& p : e.properties) {
                if (format == kAscii) {
                    if (!token(t)) missing(e, k);
                    if (!p.list) continue;
                    char* stop = nullptr;
                    const double n = std::strtod(t.c_str(), &stop);
                    if (*stop != '\0' || !(n >= 0) || n != std::floor(n) || n > double(body.size()))
                        corrupt("its PLY '" + e.name + "' element " + std::to_string(k) + " has a list count '" +
                                t + "'");
                    for (int64_t i = 0; i < int64_t(n); ++i)
                        if (!token(t)) missing(e, k);
                } else {
                    if (!p.list) {
                        if (at + size_t(p.item_size) > body.size()) missing(e, k);
                        at += size_t(p.item_size);
                        continue;
                    }
                    int64_t n = 0;
                    if (!read_count(p, n)) missing(e, k);
                    if (n < 0 || uint64_t(n) > body.size())
                        corrupt("its PLY '" + e.name + "' element " + std::to_string(k) + " has a list count " +
                                std::to_string(n));
                    if (at + size_t(n) * size_t(p.item_size) > body.size()) missing(e, k);
                    at += size_t(n) * size_t(p.item_size);
                }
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

namespace {

// The mesh's extent along its thinnest direction among: the three axes, its three
// principal axes (of the vertex cloud) and the normals of its 32 largest triangles. A flat
// sheet lies in one plane, whatever its orientation in the file, and that plane's normal is
// both a principal axis and its faces' normal, so it reads 0; a solid reads at least its
// true minimum width (an upper bound: the exact minimum width would need the convex hull).
double thinnest_extent(const Mesh& mesh) {
    std::vector<Vec3d> directions = {Vec3d::UnitX(), Vec3d::UnitY(), Vec3d::UnitZ()};
    Vec3d mean = Vec3d::Zero();
    for (const auto& v : mesh.vertices) mean += v.cast<double>();
    mean /= double(mesh.vertices.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (const auto& v : mesh.vertices) {
        const Vec3d d = v.cast<double>() - mean;
        covariance += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    for (int k = 0; k < 3; ++k) directions.push_back(solver.eigenvectors().col(k));
    std::vector<std::pair<double, size_t>> by_area;
    for (size_t f = 0; f < mesh.triangles.size(); ++f)
        by_area.emplace_back(-double(mesh.face_normal_area(f).norm()), f);
    const size_t largest = std::min<size_t>(32, by_area.size());
    std::partial_sort(by_area.begin(), by_area.begin() + ptrdiff_t(largest), by_area.end());
    for (size_t k = 0; k < largest; ++k)
        if (by_area[k].first < 0) directions.push_back(mesh.face_normal_area(by_area[k].second).cast<double>().normalized());
    double thinnest = std::numeric_limits<double>::infinity();
    for (const Vec3d& d : directions) {
        if (!d.allFinite()) continue;
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        for (const auto& v : mesh.vertices) {
            const double s = d.dot(v.cast<double>());
            lo = std::min(lo, s);
            hi = std::max(hi, s);
        }
        thinnest = std::min(thinnest, hi - lo);
    }
    return thinnest;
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
    if (extension == ".ply") check_ply(path, file_size);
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
        const double thinnest = thinnest_extent(mesh);  // already scaled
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
