// Triangle meshes: the one geometry type shared by the procedural generator,
// the assimp loader, physics, rendering and grasp annotation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace sgg::detail {

using Vec3f = Eigen::Vector3f;
using Vec3d = Eigen::Vector3d;
using Mat4d = Eigen::Matrix4d;
using Iso3d = Eigen::Isometry3d;

// Indexed triangle mesh in metres. Triangles are counter-clockwise seen from
// outside (outward normals by the right-hand rule).
struct Mesh {
    std::vector<Vec3f> vertices;
    std::vector<Eigen::Vector3i> triangles;

    size_t triangle_count() const { return triangles.size(); }
    bool empty() const { return triangles.empty(); }

    // Appends another mesh (its indices shifted), e.g. the parts of a composite.
    void append(const Mesh& other);
    // Applies a rigid transform (or any affine map) to every vertex.
    void transform(const Eigen::Affine3d& t);
    Eigen::AlignedBox3f bounds() const;
    // Unnormalised face normal (length = 2 × triangle area).
    Vec3f face_normal_area(size_t tri) const;
    double surface_area() const;
    // Signed enclosed volume (positive for a closed outward-oriented mesh).
    double signed_volume() const;
    // Centroid of the enclosed volume (assumes a closed mesh with non-zero volume).
    Vec3d volume_centroid() const;
};

// Checks topology: every edge is shared by exactly two triangles with opposite
// directions (closed, consistently oriented, manifold) and no triangle is degenerate.
struct MeshCheck {
    bool closed = false;             // every directed edge has its reverse exactly once
    size_t degenerate_triangles = 0; // zero area or repeated index
    size_t boundary_edges = 0;       // directed edges with no reverse
    size_t nonmanifold_edges = 0;    // directed edges used more than once
};
MeshCheck check_mesh(const Mesh& mesh);

// Removes triangles of zero area and unused vertices. Returns the number of
// triangles removed.
size_t remove_degenerate(Mesh& mesh);

}  // namespace sgg::detail
