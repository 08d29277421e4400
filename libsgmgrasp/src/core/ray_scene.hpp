// The ray queries every stage shares: RAII wrappers over Embree 3, one device per context
// and one scene of triangle meshes per use, answering closest hits, occlusion and inside
// tests with the library's own arithmetic. The drop's support test (scene/), the renderer
// (render/) and the finger check (annotate/) all query it. A view's scene is built in the
// left camera frame; each geometry carries the instance id that the instance mask uses (0
// support: plane or bin floor, 1..K objects, kBinInstance bin walls).
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "core/mesh.hpp"

namespace sgg::detail {

constexpr int32_t kSupportInstance = 0;
constexpr int32_t kBinInstance = 255;

class EmbreeDevice {
public:
    // `threads` bounds Embree's own BVH-build threads (1 inside DataLoader workers).
    explicit EmbreeDevice(int threads);
    ~EmbreeDevice();
    EmbreeDevice(const EmbreeDevice&) = delete;
    EmbreeDevice& operator=(const EmbreeDevice&) = delete;
    RTCDevice get() const { return device_; }

private:
    RTCDevice device_ = nullptr;
};

// Embree builds and traverses the bounding-volume hierarchy; the triangles are Embree user
// geometries whose hits the library computes itself (ray_triangle.hpp), so that every
// answer below is the same on any Embree kernel set. Where several triangles are hit at
// the same distance the lowest (geometry, primitive) wins, whatever order Embree visits
// them in.
class EmbreeScene {
public:
    // inside_queries: the scene will answer contains(), which counts every crossing along a
    // ray instead of stopping at the first.
    explicit EmbreeScene(const EmbreeDevice& device, bool inside_queries = false);
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    // Copies the mesh into the scene; returns its geometry id (0, 1, ... in call order).
    unsigned add_mesh(const Mesh& mesh, int32_t instance_id);
    void commit();
    RTCScene get() const { return scene_; }
    int32_t instance_of(unsigned geom_id) const { return geometries_.at(geom_id)->instance; }
    // The meshes as added (geometry ids 0 .. geometry_count() - 1), for the rasteriser.
    struct Geometry;
    size_t geometry_count() const { return geometries_.size(); }
    const Geometry& geometry(unsigned geom_id) const { return *geometries_.at(geom_id); }
    // The lowest z of any vertex (Embree's scene bounds are padded; this is exact).
    float lower_z() const { return lower_z_; }
    // Closest hit along a ray (origin, unit direction); returns false on a miss.
    // t is the distance along the ray, n the face normal (b - a) x (c - a), unnormalised.
    struct Hit {
        float t;
        Vec3f normal;
        unsigned geom_id;
        unsigned prim_id;
    };
    bool intersect(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far,
                   Hit& hit) const;
    // True if p lies inside one of the scene's closed surfaces. The surfaces may touch,
    // share faces or overlap (the bin's walls and floor, a mesh made of convex parts): the
    // test is a winding number, not a parity. Every triangle a ray crosses counts +1 or -1
    // by the side it is crossed from, coincident triangles included (each is counted, so a
    // face shared by two touching parts cancels out); p is inside if the sum is not 0. A ray
    // that passes within 1e-6 of an edge or vertex (a crossing counted twice, or missed) is
    // ambiguous, and the next of three fixed oblique directions is tried. Needs
    // inside_queries.
    bool contains(const Vec3f& p) const;
    // True if anything is hit within [t_near, t_far].
    bool occluded(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) const;

    // One mesh as the callbacks and the rasteriser see it.
    struct Geometry {
        Mesh mesh;
        int32_t instance;
        unsigned id;
        bool count_crossings;  // inside_queries: occlusion queries count instead of stopping
    };

private:
    RTCDevice device_;
    RTCScene scene_ = nullptr;
    bool inside_queries_ = false;
    float lower_z_;
    std::vector<std::unique_ptr<Geometry>> geometries_;
};

}  // namespace sgg::detail
