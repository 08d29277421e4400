// The sensor's depth registered to its colour camera, as librealsense's rs2::align to the
// colour stream does it: every pixel of valid depth z is a square footprint, [u - 1/2, u + 1/2]
// x [v - 1/2, v + 1/2] at depth z, whose corners are moved into the colour camera and projected
// there; each colour pixel whose centre the projected footprint covers gets the point's depth,
// the nearest where several land, and 0 where none does. Unlike librealsense, which copies the
// depth camera's z, the value is the depth along the colour camera's own axis (the two differ by
// the colour camera's z offset). The colour camera's axes are the left camera's.
#pragma once

#include "core/camera.hpp"

namespace sgg::detail {

// depth: from.width x from.height (0 = invalid); out: to.width x to.height, overwritten.
// position: the colour camera's centre in the left camera frame.
void register_depth(const Intrinsics& from, const float* depth, const Intrinsics& to, const Vec3d& position,
                    float* out);

}  // namespace sgg::detail
