// RAII wrappers over Embree 3: one device per context, one scene per sample.
// The scene is built in the left camera frame; each geometry carries the
// instance id that the instance mask uses (0 support: plane or bin floor, 1..K
// objects, kBinInstance bin walls).
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <vector>

#include "mesh.hpp"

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

class EmbreeScene {
public:
    // inside_queries: the scene will answer contains(), which needs Embree's context filter
    // (every hit along a ray, not only the closest); off for rendering scenes.
    explicit EmbreeScene(const EmbreeDevice& device, bool inside_queries = false);
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    // Copies the mesh into an Embree triangle geometry; returns its geometry id.
    unsigned add_mesh(const Mesh& mesh, int32_t instance_id);
    void commit();
    RTCScene get() const { return scene_; }
    int32_t instance_of(unsigned geom_id) const { return instance_ids_.at(geom_id); }
    // Closest hit along a ray (origin, unit direction); returns false on a miss.
    // t is the distance along the ray, n the geometric normal (unnormalised, as Embree gives it).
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
    // True if anything is hit within (t_near, t_far).
    bool occluded(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) const;

private:
    RTCDevice device_;
    RTCScene scene_ = nullptr;
    bool inside_queries_ = false;
    std::vector<int32_t> instance_ids_;
};

}  // namespace sgg::detail
