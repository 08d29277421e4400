// Pinhole camera model of a rectified stereo pair (left camera is the reference).
// Camera frame convention (OpenCV): x right, y down, z forward along the optical axis.
// Pixel (u, v) = (column, row); the centre of pixel (0, 0) is at (0, 0).
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/mesh.hpp"

namespace sgg::detail {

struct Intrinsics {
    int32_t width = 640;
    int32_t height = 480;
    double fx = 543.0, fy = 543.0;  // focal lengths in pixels
    double cx = 319.5, cy = 239.5;  // principal point in pixels
    double baseline = 0.065;        // metres; right camera centre is at (+baseline, 0, 0) in the left frame

    // Projection of a point in the left camera frame (z > 0).
    Eigen::Vector2d project(const Vec3d& p) const {
        return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
    }
    // The point at depth z that projects onto pixel (u, v): project's inverse.
    Vec3d unproject(double u, double v, double z) const { return {(u - cx) * z / fx, (v - cy) * z / fy, z}; }
    // Disparity (pixels) of a point at depth z: d = b·f/z, and z = b·f/d.
    double disparity_at(double z) const { return baseline * fx / z; }
    // The depth image the sensor reports: z = b·f/d in float, 0 where unmatched (d = 0).
    void depth_from_disparity(const float* disparity, size_t n, float* depth) const {
        const float bf = float(baseline * fx);
        for (size_t i = 0; i < n; ++i)
            if (disparity[i] > 0) depth[i] = bf / disparity[i];
    }
};

}  // namespace sgg::detail
