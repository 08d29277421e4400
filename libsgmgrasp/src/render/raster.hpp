// Rasterised visibility: which triangle each pixel of a pinhole view sees, and how far.
// Renders primary visibility for both cameras and the shadow maps of the lights (stereo_render.cpp)
// from one list of the view's triangles, in the library's own integer and double arithmetic,
// so the result is the same bytes on any CPU (no Embree kernel set is involved).
//
// Each pixel has one sample, at (x + offset_x, y + offset_y) in the camera's pixel
// coordinates (the centre of pixel (0, 0) is (0, 0)). A triangle covers a sample by exact
// 64-bit edge functions on vertices snapped to 1/256 pixel, with a fill rule that gives a
// sample on an edge shared by two triangles to exactly one of them (no cracks, no double
// hits). Triangles are clipped to z >= kRasterNear and to a guard band around the image
// first. The nearest triangle wins by its inverse depth at the sample, computed from the
// unclipped triangle's plane; equal inverse depths go to the lower triangle index, so the
// result does not depend on the order triangles are drawn in, nor on the thread count.
#pragma once

#include <cstdint>
#include <vector>

#include "core/isa.hpp"
#include "core/mesh.hpp"

namespace sgg::detail {

constexpr uint32_t kNoTriangle = 0xFFFFFFFFu;
constexpr double kRasterNear = 1e-3;  // metres: nearer than this nothing is drawn

// Every triangle of a view, in the left camera frame, indexed in the order added: triangle
// i belongs to geometry geometry[i] (the EmbreeScene geometry id of its mesh); normal[i] is
// (b - a) x (c - a), unnormalised.
struct SceneTriangles {
    std::vector<Vec3d> a, b, c, normal;
    std::vector<uint32_t> geometry;

    size_t size() const { return a.size(); }
    void add_mesh(const Mesh& mesh, uint32_t geometry_id);
};

// A pinhole view whose axes are those of the left camera frame, centred at `origin`.
struct RasterView {
    Vec3d origin = Vec3d::Zero();
    double fx = 1, fy = 1, cx = 0, cy = 0;
    int32_t width = 0, height = 0;

    // The ray direction through pixel coordinates (u, v), with z = 1.
    Vec3d direction(double u, double v) const { return Vec3d((u - cx) / fx, (v - cy) / fy, 1.0); }
};

struct VisibilityBuffer {
    int32_t width = 0, height = 0;
    std::vector<uint32_t> triangle;  // W*H, kNoTriangle where nothing is hit
    std::vector<double> inv_depth;   // W*H, 1/z of the hit (0 where nothing is hit)
};

// Draws every triangle into `out` (resized to the view), with samples at the given offset.
// Each row of a triangle is drawn in AVX2 spans of four pixels with `isa` kAvx2: the same
// integer edge functions and inverse-depth plane, so the same buffer.
void rasterize(const SceneTriangles& triangles, const RasterView& view, double offset_x, double offset_y,
               int threads, VisibilityBuffer& out, ShadeIsa isa = ShadeIsa::kScalar);

}  // namespace sgg::detail
