// The drop: ODE rigid-body simulation of the scene's objects falling onto the
// support plane or into the bin, run until every body is at rest or the time
// limit is reached. Objects collide as their exact triangle meshes.
#pragma once

#include "scene.hpp"

namespace sgg::detail {

struct PhysicsParams {
    double step_s = 1.0 / 400.0;
    double time_limit_s = 4.0;
    double rest_linear_velocity = 0.01;   // m/s
    double rest_angular_velocity = 0.1;   // rad/s
};

// Moves scene.objects[i].pose_world to the rest poses; sets scene.settled and
// scene.settle_time_s. Throws Error(kPhysics) if the simulation diverges.
void simulate_drop(Scene& scene, const PhysicsParams& params);

// Largest depth (metres) by which any object vertex lies below the support
// surface (plane or bin floor); 0 if none. Used after the drop and in tests.
double support_penetration(const Scene& scene);

}  // namespace sgg::detail
