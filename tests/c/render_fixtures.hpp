// Small fixtures for renderer-level tests: a pinhole camera with a centred
// principal point, a plane facing the camera, plain grey materials, a
// noiseless sensor, and generated views of dropped shape-family scenes.
#pragma once

#include <memory>

#include "core/camera.hpp"
#include "config.hpp"
#include "core/mesh.hpp"
#include "scene/physics.hpp"
#include "scene/procedural.hpp"
#include "render/stereo_render.hpp"
#include "scene/scene.hpp"
#include "render/view_scene.hpp"
#include "scene/viewpoint.hpp"
#include "test_configs.h"

namespace sgg::render_fixtures {

using namespace sgg::detail;

inline Intrinsics centred_intrinsics(int width, int height, double focal, double baseline = 0.065) {
    Intrinsics K;
    K.width = width;
    K.height = height;
    K.fx = K.fy = focal;
    K.cx = 0.5 * (width - 1);
    K.cy = 0.5 * (height - 1);
    K.baseline = baseline;
    return K;
}

// A square of side 2*half at depth z (left camera frame), normal towards the camera.
inline Mesh facing_plane(double z, double half = 5.0) {
    Mesh m;
    const float h = float(half), d = float(z);
    m.vertices = {Vec3f(-h, -h, d), Vec3f(h, -h, d), Vec3f(h, h, d), Vec3f(-h, h, d)};
    m.triangles = {{0, 2, 1}, {0, 3, 2}};
    return m;
}

inline SurfaceMaterials grey_materials(size_t geometries) {
    SurfaceMaterials m;
    m.by_geometry.assign(geometries, Material{});
    m.textured_support.assign(geometries, false);
    return m;
}

inline RenderSettings noiseless(const Intrinsics& K) {
    RenderSettings s;
    s.intrinsics = K;
    s.shot_noise = 0;
    s.read_noise = 0;
    return s;
}

// The default config in rc_visard's 320 x 240 Medium mode, on 2 threads.
inline sgg_config medium_mode_config() {
    sgg_config c = default_config();
    sgg_test_set_medium_mode(&c);
    c.threads = 2;
    return c;
}

// Scene `scene_seed` of config c's object counts drawn from the shape families, dropped and
// seen from the camera pose of `pose_seed`.
struct FamilyView {
    explicit FamilyView(const EmbreeDevice& device) : view(device) {}
    Scene scene;
    ViewScene view;
};

inline std::unique_ptr<FamilyView> dropped_family_view(const sgg_config& c, EmbreeDevice& device, uint64_t scene_seed,
                                                       uint64_t pose_seed) {
    ObjectSource source;
    for (int32_t f = 0; f < kShapeFamilyCount; ++f) source.families.push_back(f);
    auto out = std::make_unique<FamilyView>(device);
    out->scene = build_scene(scene_params_of(c), source, scene_seed);
    simulate_drop(out->scene, physics_params_of(c), device);
    assemble_view(out->scene, sample_camera_pose(viewpoint_params_of(c), out->scene, pose_seed), out->view);
    return out;
}

}  // namespace sgg::render_fixtures
