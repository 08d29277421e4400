// The drop's trimesh-plane contacts: what ODE 0.16's OPCODE collider
// (collision_trimesh_plane.cpp) returns for a trimesh resting on a plane, bit for bit and
// in its order, at a fraction of its cost. ODE fetches and transforms the three vertices
// of every triangle, so each vertex about six times, on every step of every object that
// touches the plane (a quarter of a plane drop's profile; this is a tenth of the faster
// drop's). This transforms each vertex once and returns at once when none lies behind the
// plane. physics.cpp calls it from the near callback in place of dCollide for trimesh-plane
// pairs; test_drop checks it against dCollide itself.
#pragma once

#include <ode/ode.h>

#include <vector>

#include "core/mesh.hpp"

namespace sgg::detail {

// One object's collision mesh as its ODE trimesh data was built from it (ODE keeps
// pointers into these arrays, so they live as long as the geom).
struct CollisionMesh {
    explicit CollisionMesh(const Mesh& mesh);  // the mesh's vertices and triangles, flattened
    // Builds `data` from these arrays (single precision: OPCODE reads floats).
    void build(dTriMeshDataID data) const;

    std::vector<float> vertices;  // x, y, z per vertex
    std::vector<dTriIndex> indices;
};

// Reused between calls, so a drop allocates once.
struct PlaneContactScratch {
    std::vector<dReal> depths, world;
};

// The contacts of `trimesh` (built from `mesh`) with `plane`, as dCollide(first, second,
// max_contacts, ...) gives them, where (first, second) is (trimesh, plane) if mesh_first,
// else (plane, trimesh): each vertex that lies behind the plane (ODE reads the vertex as a
// float, then rotates and translates it in double), in the order of its first corner in
// the index buffer, becomes one contact at the vertex with the plane's normal and its
// depth; at most max_contacts. For the reversed pair dCollide flips the normals and swaps
// g1/g2 and side1/side2, and so does this. Returns the count written to contacts[i].geom.
int trimesh_plane_contacts(const CollisionMesh& mesh, dGeomID trimesh, dGeomID plane, bool mesh_first,
                           int max_contacts, dContact* contacts, PlaneContactScratch& scratch);

}  // namespace sgg::detail
