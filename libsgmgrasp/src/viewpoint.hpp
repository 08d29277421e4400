// Camera pose of one view: distance, tilt from vertical, azimuth and roll drawn
// from the view seed, aimed at the objects.
#pragma once

#include "scene.hpp"
#include "sgmgrasp.h"

namespace sgg::detail {

// world_from_left_camera. The optical axis (camera +z) points at the aim point,
// the mean object position on the support with up to camera_aim_jitter_m of
// horizontal jitter.
Iso3d sample_camera_pose(const sgg_config& config, const Scene& scene, uint64_t view_seed);

}  // namespace sgg::detail
