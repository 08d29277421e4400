#include "scene/trimesh_plane.hpp"

namespace sgg::detail {

CollisionMesh::CollisionMesh(const Mesh& mesh) {
    vertices.reserve(mesh.vertices.size() * 3);
    for (const auto& v : mesh.vertices)
        for (int k = 0; k < 3; ++k) vertices.push_back(v[k]);
    indices.reserve(mesh.triangles.size() * 3);
    for (const auto& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) indices.push_back(dTriIndex(t[k]));
}

void CollisionMesh::build(dTriMeshDataID data) const {
    dGeomTriMeshDataBuildSingle(data, vertices.data(), 3 * sizeof(float), int(vertices.size() / 3), indices.data(),
                                int(indices.size()), 3 * sizeof(dTriIndex));
}

int trimesh_plane_contacts(const CollisionMesh& mesh, dGeomID trimesh, dGeomID plane, bool mesh_first,
                           int max_contacts, dContact* contacts, PlaneContactScratch& scratch) {
    const dReal* pos = dGeomGetPosition(trimesh);
    const dReal* R = dGeomGetRotation(trimesh);
    dVector4 p;
    dGeomPlaneGetParams(plane, p);
    const size_t count = mesh.vertices.size() / 3;
    scratch.depths.resize(count);
    scratch.world.resize(3 * count);
    bool any_behind = false;
    for (size_t i = 0; i < count; ++i) {
        // ODE's expressions in its order (dMultiply0_331, then the translation, then
        // p[3] - dot(p, v)); the library is built without FMA contraction, as ODE is.
        const float* v = &mesh.vertices[3 * i];
        const dReal x = v[0], y = v[1], z = v[2];
        dReal* w = &scratch.world[3 * i];
        for (int r = 0; r < 3; ++r) w[r] = R[4 * r] * x + R[4 * r + 1] * y + R[4 * r + 2] * z + pos[r];
        scratch.depths[i] = p[3] - (p[0] * w[0] + p[1] * w[1] + p[2] * w[2]);
        any_behind |= scratch.depths[i] > 0;
    }
    if (!any_behind) return 0;
    const dReal sign = mesh_first ? 1 : -1;
    int n = 0;
    for (size_t k = 0; k < mesh.indices.size() && n < max_contacts; ++k) {
        const size_t vertex = mesh.indices[k];
        if (!(scratch.depths[vertex] > 0)) continue;  // in front of the plane, or already a contact
        dContactGeom& c = contacts[n++].geom;
        for (int r = 0; r < 3; ++r) {
            c.pos[r] = scratch.world[3 * vertex + r];
            c.normal[r] = sign * p[r];
        }
        c.depth = scratch.depths[vertex];
        scratch.depths[vertex] = 0;  // ODE takes each vertex once
        const int triangle = int(k / 3);
        c.g1 = mesh_first ? trimesh : plane;
        c.g2 = mesh_first ? plane : trimesh;
        c.side1 = mesh_first ? triangle : -1;
        c.side2 = mesh_first ? -1 : triangle;
    }
    return n;
}

}  // namespace sgg::detail
