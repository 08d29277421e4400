// The drop: ODE rigid-body simulation of the scene's objects falling onto the
// support plane or into the bin, run until every body is at rest or the time
// limit is reached. Objects collide as their exact triangle meshes.
#pragma once

#include <string>
#include <vector>

#include "core/ray_scene.hpp"
#include "scene/scene.hpp"

namespace sgg::detail {

struct PhysicsParams {
    double step_s = 1.0 / 400.0;
    double time_limit_s = 6.0;
    double rest_linear_velocity = 0.01;   // m/s
    double rest_angular_velocity = 0.1;   // rad/s
};

// Moves scene.objects[i].pose_world to the rest poses; sets scene.settled and
// scene.settle_time_s. Throws Error(kPhysics) if the simulation diverges.
// ODE's soft contacts between triangle meshes can leave objects a few
// millimetres inside each other; a final pass lifts each object (lowest first)
// until none of its vertices lies more than kMaxPenetration inside the support,
// the bin or an object below it, checked exactly on the meshes with Embree, then
// measures how far each lifted object now stands above what is below it
// (support_gaps). scene.settled is true only if ODE came to rest before the time
// limit and no object is left more than kMaxSupportGap above its support.
constexpr double kMaxPenetration = 0.0005;
constexpr double kMaxSupportGap = 0.001;
// ODE's own messages (dMessage, e.g. "bucket overflow") never reach stderr: they are kept
// per thread and physics_messages() returns those of this thread's last simulate_drop.
// What makes ODE call its fatal dError or dDebug (an empty or degenerate mesh, a vertex
// that is not finite or absurdly far, a pose that is not finite, not a rotation or too far
// away, a bad time step) is refused first by check_droppable, as Error(kPhysics) naming the
// object and the reason; should ODE call them all the same (a bug), the process aborts with
// ODE's message on stderr: no exception unwinds through ODE's frames.
void simulate_drop(Scene& scene, const PhysicsParams& params, const EmbreeDevice& device);
constexpr double kMinDropMeshSize = 1e-4;   // metres across: the smallest mesh the drop takes
constexpr double kMaxDropDistance = 100.0;  // metres: the farthest an object may start from the origin
void check_droppable(const Scene& scene, const PhysicsParams& params);
const std::vector<std::string>& physics_messages();

// Number of vertices of object `index` that lie deeper than `depth` inside
// the objects flagged in `against` or (with include_bin) the bin: a vertex
// pulled `depth` towards the object's centre that is still inside another body.
size_t count_deep_vertices(const Scene& scene, size_t index, double depth, const EmbreeDevice& device,
                           const std::vector<bool>& against, bool include_bin = true);

// For each object, the vertical distance (metres, >= 0) from its underside to the nearest
// thing below it: the support plane, the bin or another object. Rays are cast straight
// down from points spread over the object's downward-facing triangles (at most `spacing`
// apart) and straight up from those of the other objects, so that a sharp corner beneath a
// flat face is found as well as a flat face beneath a corner. An object resting on
// something reads 0 (or the depth of the ODE contact layer); one left hovering reads its
// height above its support. With `only`, the objects not flagged in it are skipped (gap 0).
// An object's rays stop at the first distance of at most `enough`, which is then its gap: a
// caller that only asks whether each object is within `enough` of its support casts a few
// rays per resting object instead of thousands.
std::vector<double> support_gaps(const Scene& scene, const EmbreeDevice& device, double spacing = 0.002,
                                 const std::vector<bool>* only = nullptr, double enough = 0);

// Largest depth (metres) by which any object vertex lies below the support
// surface (plane or bin floor); 0 if none. Used after the drop and in tests.
double support_penetration(const Scene& scene);

}  // namespace sgg::detail
