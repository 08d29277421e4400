// Camera pose of one view: distance, tilt from vertical, azimuth and roll drawn
// from the view seed, aimed at the objects.
#pragma once

#include "scene/scene.hpp"

namespace sgg::detail {

// The range the view is drawn from (config.cpp fills it from sgg_config; these
// defaults are sgg_config_init's).
struct ViewpointParams {
    double camera_distance_min = 0.30, camera_distance_max = 0.80;  // metres to the aim point
    double camera_tilt_max_deg = 35.0;      // from vertical, plane scenes
    double camera_tilt_max_bin_deg = 15.0;  // bin scenes
    double camera_aim_jitter_m = 0.03;
};

// world_from_left_camera. The optical axis (camera +z) points at the aim point,
// the mean object position on the support with up to camera_aim_jitter_m of
// horizontal jitter.
Iso3d sample_camera_pose(const ViewpointParams& params, const Scene& scene, uint64_t view_seed);

}  // namespace sgg::detail
