// Small fixtures for renderer-level tests: a pinhole camera with a centred
// principal point, a plane facing the camera, plain grey materials and a
// noiseless sensor.
#pragma once

#include "camera.hpp"
#include "mesh.hpp"
#include "render.hpp"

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

}  // namespace sgg::render_fixtures
