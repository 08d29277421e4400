// Small hand-built scenes for the grasp-annotation test and benchmark: a camera looking
// straight down (the left camera frame: x right, y down, z forward), objects at z ~ 0.5 m
// resting on a support plane at z = kSupportZ behind them, and an instance mask ray cast
// from the Embree scene as the renderer would label it.
//
// The shapes are the library's own primitives (procedural.hpp), posed in the camera
// frame, so the tests exercise the same meshes the generator produces.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "annotate/annotate.hpp"
#include "core/ray_scene.hpp"
#include "core/mesh.hpp"
#include "scene/procedural.hpp"

namespace sgg::test_scenes {

using detail::Mesh;
using detail::Vec3d;
using detail::Vec3f;

constexpr double kPi = 3.14159265358979323846;
constexpr float kSupportZ = 0.55f;  // camera-frame depth of the support plane, metres

// Translation to `centre`, then a yaw about the camera z axis, applied after a roll about x.
inline Eigen::Affine3d pose(const Vec3d& centre, double yaw = 0, double roll_x = 0) {
    return Eigen::Translation3d(centre) * Eigen::AngleAxisd(yaw, Vec3d::UnitZ()) *
           Eigen::AngleAxisd(roll_x, Vec3d::UnitX());
}

// Box with half extents `half` (local axes), placed by `t`.
inline Mesh box_at(const Vec3f& half, const Eigen::Affine3d& t) {
    Mesh m = detail::make_box(2.0 * half.x(), 2.0 * half.y(), 2.0 * half.z());
    m.transform(t);
    return m;
}

// Cylinder with its axis along local z, `segments` sides and flat fan caps, placed by `t`.
inline Mesh cylinder_at(float radius, float half_length, int segments, const Eigen::Affine3d& t) {
    Mesh m = detail::make_cylinder(radius, 2.0 * half_length, segments);
    m.transform(t);
    return m;
}

// UV sphere with `segments` slices and segments / 2 stacks (poles on the camera z axis, so an
// even stack count puts a vertex ring on the equator), centred at `centre`.
inline Mesh sphere_at(float radius, int segments, const Vec3d& centre) {
    Mesh m = detail::make_sphere(radius, segments);
    m.transform(pose(centre));
    return m;
}

// A 4 m square at z = kSupportZ, facing the camera (normal -z).
inline Mesh make_support() {
    Mesh m;
    m.vertices = {{-2, -2, kSupportZ}, {2, -2, kSupportZ}, {2, 2, kSupportZ}, {-2, 2, kSupportZ}};
    m.triangles = {{0, 2, 1}, {0, 3, 2}};
    return m;
}

// Owns the meshes, the Embree scene and the ray-cast mask of one test scene; the support
// plane is always there.
class TestScene {
public:
    TestScene() : device_(1) { add_obstacle(make_support(), detail::kSupportInstance); }
    void add_object(Mesh m, int32_t id) {
        objects_.push_back(std::move(m));
        ids_.push_back(id);
    }
    void add_obstacle(Mesh m, int32_t id) {
        obstacles_.push_back(std::move(m));
        obstacle_ids_.push_back(id);
    }
    const Mesh& object(size_t i) const { return objects_[i]; }
    const std::vector<uint8_t>& mask() const { return mask_; }

    // Commits the Embree scene, ray casts the mask (one ray per pixel centre) and returns
    // the annotator's input, valid while this TestScene lives and until the next build().
    const detail::AnnotateInput& build() {
        scene_ = std::make_unique<detail::EmbreeScene>(device_);
        for (size_t i = 0; i < objects_.size(); ++i) scene_->add_mesh(objects_[i], ids_[i]);
        for (size_t i = 0; i < obstacles_.size(); ++i) scene_->add_mesh(obstacles_[i], obstacle_ids_[i]);
        scene_->commit();
        const detail::Intrinsics& k = input_.intrinsics;
        mask_.assign(size_t(k.width) * k.height, 0);
        for (int v = 0; v < k.height; ++v)
            for (int u = 0; u < k.width; ++u) {
                const Vec3f dir = Vec3f(float((u - k.cx) / k.fx), float((v - k.cy) / k.fy), 1.0f).normalized();
                detail::EmbreeScene::Hit hit;
                if (scene_->intersect(Vec3f::Zero(), dir, 0.0f, 10.0f, hit))
                    mask_[size_t(v) * k.width + u] = uint8_t(scene_->instance_of(hit.geom_id));
            }
        input_.objects.clear();
        for (size_t i = 0; i < objects_.size(); ++i) input_.objects.push_back({&objects_[i], ids_[i]});
        input_.scene = scene_.get();
        input_.mask = mask_.data();
        return input_;
    }

private:
    detail::EmbreeDevice device_;
    std::unique_ptr<detail::EmbreeScene> scene_;
    std::vector<Mesh> objects_, obstacles_;
    std::vector<int32_t> ids_, obstacle_ids_;
    std::vector<uint8_t> mask_;
    detail::AnnotateInput input_;
};

}  // namespace sgg::test_scenes
