#include "core/mesh.hpp"

#include <algorithm>
#include <unordered_map>

namespace sgg::detail {

void Mesh::append(const Mesh& other) {
    const int offset = int(vertices.size());
    vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
    triangles.reserve(triangles.size() + other.triangles.size());
    for (const auto& t : other.triangles) triangles.push_back(t.array() + offset);
}

void Mesh::transform(const Eigen::Affine3d& t) {
    for (auto& v : vertices) v = (t * v.cast<double>()).cast<float>();
    // A reflection would flip the winding; keep triangles outward-facing.
    if (t.linear().determinant() < 0)
        for (auto& tri : triangles) std::swap(tri[1], tri[2]);
}

Eigen::AlignedBox3f Mesh::bounds() const {
    Eigen::AlignedBox3f box;
    for (const auto& v : vertices) box.extend(v);
    return box;
}

Vec3f Mesh::face_normal_area(size_t tri) const {
    const auto& t = triangles[tri];
    const Vec3f& a = vertices[t[0]];
    return (vertices[t[1]] - a).cross(vertices[t[2]] - a);
}

double Mesh::surface_area() const {
    double area = 0;
    for (size_t i = 0; i < triangles.size(); ++i) area += 0.5 * face_normal_area(i).norm();
    return area;
}

double Mesh::signed_volume() const {
    double volume = 0;
    for (const auto& t : triangles) {
        const Vec3d a = vertices[t[0]].cast<double>();
        const Vec3d b = vertices[t[1]].cast<double>();
        const Vec3d c = vertices[t[2]].cast<double>();
        volume += a.dot(b.cross(c)) / 6.0;
    }
    return volume;
}

Vec3d Mesh::volume_centroid() const {
    double volume = 0;
    Vec3d moment = Vec3d::Zero();
    for (const auto& t : triangles) {
        const Vec3d a = vertices[t[0]].cast<double>();
        const Vec3d b = vertices[t[1]].cast<double>();
        const Vec3d c = vertices[t[2]].cast<double>();
        const double v = a.dot(b.cross(c)) / 6.0;  // tetrahedron with the origin
        volume += v;
        moment += v * (a + b + c) / 4.0;
    }
    return std::abs(volume) > 0 ? Vec3d(moment / volume) : Vec3d::Zero();
}

MeshCheck check_mesh(const Mesh& mesh) {
    MeshCheck result;
    std::unordered_map<uint64_t, int> directed;  // (from, to) -> count
    directed.reserve(mesh.triangles.size() * 3);
    auto key = [](int a, int b) { return (uint64_t(uint32_t(a)) << 32) | uint32_t(b); };
    for (size_t i = 0; i < mesh.triangles.size(); ++i) {
        const auto& t = mesh.triangles[i];
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] ||
            mesh.face_normal_area(i).squaredNorm() == 0.0f) {
            ++result.degenerate_triangles;
        }
        for (int e = 0; e < 3; ++e) ++directed[key(t[e], t[(e + 1) % 3])];
    }
    for (const auto& [k, count] : directed) {
        const int from = int(k >> 32), to = int(k & 0xFFFFFFFFu);
        if (count > 1) ++result.nonmanifold_edges;
        auto reverse = directed.find(key(to, from));
        if (reverse == directed.end()) ++result.boundary_edges;
    }
    result.closed = !mesh.triangles.empty() && result.boundary_edges == 0 &&
                    result.nonmanifold_edges == 0;
    return result;
}

size_t remove_degenerate(Mesh& mesh) {
    const size_t before = mesh.triangles.size();
    std::vector<Eigen::Vector3i> kept;
    kept.reserve(before);
    for (size_t i = 0; i < before; ++i) {
        const auto& t = mesh.triangles[i];
        if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2] &&
            mesh.face_normal_area(i).squaredNorm() > 0.0f)
            kept.push_back(t);
    }
    std::vector<int> remap(mesh.vertices.size(), -1);
    std::vector<Vec3f> used;
    for (auto& t : kept)
        for (int e = 0; e < 3; ++e) {
            int& r = remap[t[e]];
            if (r < 0) {
                r = int(used.size());
                used.push_back(mesh.vertices[t[e]]);
            }
            t[e] = r;
        }
    mesh.vertices = std::move(used);
    mesh.triangles = std::move(kept);
    return before - mesh.triangles.size();
}

}  // namespace sgg::detail
