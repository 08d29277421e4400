#include "scene/viewpoint.hpp"

#include <cmath>

#include "core/rng.hpp"

namespace sgg::detail {

Iso3d sample_camera_pose(const ViewpointParams& params, const Scene& scene, uint64_t view_seed) {
    Rng rng(view_seed);
    Vec3d aim = Vec3d::Zero();
    for (const auto& obj : scene.objects) aim += obj.pose_world.translation();
    aim /= double(std::max<size_t>(1, scene.objects.size()));
    aim.z() = scene.bin.floor_top();
    const double jitter_r = params.camera_aim_jitter_m * std::sqrt(rng.uniform());
    const double jitter_a = rng.uniform(0, 2 * M_PI);
    aim += Vec3d(jitter_r * std::cos(jitter_a), jitter_r * std::sin(jitter_a), 0);

    const double distance = rng.uniform(params.camera_distance_min, params.camera_distance_max);
    const double tilt_max = scene.bin.present ? params.camera_tilt_max_bin_deg : params.camera_tilt_max_deg;
    const double tilt = rng.uniform(0, tilt_max) * M_PI / 180;
    const double azimuth = rng.uniform(0, 2 * M_PI);
    const double roll = rng.uniform(0, 2 * M_PI);

    const Vec3d from_aim(std::sin(tilt) * std::cos(azimuth), std::sin(tilt) * std::sin(azimuth), std::cos(tilt));
    const Vec3d centre = aim + distance * from_aim;
    const Vec3d z_axis = -from_aim;
    // Any basis around the optical axis, then the random roll about it.
    const Vec3d x0 = z_axis.unitOrthogonal();
    const Vec3d y0 = z_axis.cross(x0);
    const Vec3d x_axis = std::cos(roll) * x0 + std::sin(roll) * y0;
    const Vec3d y_axis = z_axis.cross(x_axis);

    Iso3d pose = Iso3d::Identity();
    pose.linear().col(0) = x_axis;
    pose.linear().col(1) = y_axis;
    pose.linear().col(2) = z_axis;
    pose.translation() = centre;
    return pose;
}

}  // namespace sgg::detail
