#include "scene/physics.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <string>
#include <mutex>
#include <vector>

#include "core/error.hpp"
#include "core/process_local.hpp"
#include "scene/mesh_io.hpp"
#include "scene/trimesh_plane.hpp"

namespace sgg::detail {

namespace {

constexpr int kMaxContacts = 48;
constexpr double kDensity = 600.0;          // kg/m^3: household plastics and wood
constexpr int kRestStepsRequired = 12;       // consecutive quiet steps before "at rest"
// ODE's soft contacts can keep a resting body's instantaneous velocity above the rest
// thresholds for seconds: an object leaning on another jitters at a few tenths of a rad/s
// while it creeps a few millimetres (seen on 3-object plane scenes that ran to the time
// limit). So a drop is also at rest once every body has stayed, at every step of this
// window, within the distance and the angle that the thresholds allow over the window of
// where it was at its start. Every step counts, not only the window's end: a bounce can
// return to its starting height one window later.
constexpr double kRestWindowS = 0.25;

Vec3d position_of(dBodyID body) {
    const dReal* p = dBodyGetPosition(body);
    return Vec3d(p[0], p[1], p[2]);
}

Eigen::Quaterniond orientation_of(dBodyID body) {
    const dReal* q = dBodyGetQuaternion(body);  // ODE's order: w, x, y, z
    return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized();
}

// This thread's last drop: ODE's distinct messages, how often each came, and the lines
// physics_messages() returns.
thread_local std::vector<std::string> t_ode_messages;
thread_local std::vector<int> t_ode_counts;
thread_local std::vector<std::string> t_ode_lines;

std::string format_ode(int errnum, const char* msg, va_list ap) {
    char buf[512];
    std::vsnprintf(buf, sizeof(buf), msg ? msg : "", ap);
    return "ODE " + std::to_string(errnum) + ": " + buf;
}

// dMessage: a warning ("bucket overflow"); kept for sgg_sample_warnings, never printed.
void ode_message(int errnum, const char* msg, va_list ap) {
    const std::string line = format_ode(errnum, msg, ap);
    for (size_t i = 0; i < t_ode_messages.size(); ++i)
        if (t_ode_messages[i] == line) {
            ++t_ode_counts[i];
            return;
        }
    if (t_ode_messages.size() < 32) {
        t_ode_messages.push_back(line);
        t_ode_counts.push_back(1);
    }
}

// dError and dDebug (an internal assertion such as "!bSafeNormalize4Fault" on absurd
// geometry) are ODE's fatal errors: it exit()s or abort()s once the handler returns, and
// nothing may unwind through its frames (its state would be left half-built). simulate_drop
// refuses beforehand what makes ODE call them (check_droppable), so reaching this is a bug of
// the library: it says so on stderr and aborts.
[[noreturn]] void ode_fatal(int errnum, const char* msg, va_list ap) {
    const std::string line = format_ode(errnum, msg, ap);
    std::fprintf(stderr,
                 "sgmgrasp: fatal: the drop simulation failed inside ODE (%s); the input passed "
                 "simulate_drop's checks, so this is a bug of libsgmgrasp\n",
                 line.c_str());
    std::fflush(stderr);
    std::abort();
}

// ODE's global initialisation is idempotent through call_once; each thread that
// runs collision detection must also allocate its per-thread data. The handlers are
// process-wide, set once here.
void ensure_ode_ready() {
    static std::once_flag once;
    std::call_once(once, [] {
        dSetMessageHandler(&ode_message);
        dSetErrorHandler(&ode_fatal);
        dSetDebugHandler(&ode_fatal);
        dInitODE2(0);
    });
    dAllocateODEDataForThread(dAllocateMaskAll);
}

struct World {
    dWorldID world = nullptr;
    dSpaceID space = nullptr;
    dJointGroupID contacts = nullptr;
    std::vector<dTriMeshDataID> mesh_data;
    std::deque<CollisionMesh> meshes;  // a deque: geoms point at its elements
    PlaneContactScratch plane_scratch;
    ~World() {
        if (contacts) dJointGroupDestroy(contacts);
        if (space) dSpaceDestroy(space);  // destroys the geoms it contains
        for (auto d : mesh_data) dGeomTriMeshDataDestroy(d);
        if (world) dWorldDestroy(world);
    }
};

void near_callback(void* data, dGeomID a, dGeomID b) {
    auto* w = static_cast<World*>(data);
    dBodyID ba = dGeomGetBody(a), bb = dGeomGetBody(b);
    if (!ba && !bb) return;  // static against static
    dContact contact[kMaxContacts];
    // Trimesh-plane pairs: ODE's contacts, computed faster (trimesh_plane.hpp). Every
    // trimesh geom's data is its CollisionMesh.
    const auto mesh_of = [](dGeomID g) -> const CollisionMesh& {
        return *static_cast<const CollisionMesh*>(dGeomGetData(g));
    };
    const int class_a = dGeomGetClass(a), class_b = dGeomGetClass(b);
    const int n =
        class_a == dTriMeshClass && class_b == dPlaneClass
            ? trimesh_plane_contacts(mesh_of(a), a, b, true, kMaxContacts, contact, w->plane_scratch)
        : class_a == dPlaneClass && class_b == dTriMeshClass
            ? trimesh_plane_contacts(mesh_of(b), b, a, false, kMaxContacts, contact, w->plane_scratch)
            : dCollide(a, b, kMaxContacts, &contact[0].geom, sizeof(dContact));
    for (int i = 0; i < n; ++i) {
        // Rolling friction: without it a ball or can keeps rolling (and
        // bouncing between bin walls) long after a real one would stop.
        contact[i].surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM | dContactBounce | dContactRolling;
        contact[i].surface.rho = 0.02;
        contact[i].surface.rho2 = 0.02;
        contact[i].surface.rhoN = 0.01;
        contact[i].surface.mu = 0.6;
        contact[i].surface.bounce = 0.1;
        contact[i].surface.bounce_vel = 0.2;
        contact[i].surface.soft_erp = 0.8;
        contact[i].surface.soft_cfm = 1e-6;
        dJointID j = dJointCreateContact(w->world, w->contacts, &contact[i]);
        dJointAttach(j, ba, bb);
    }
}

dGeomID add_trimesh(World& w, const Mesh& mesh) {
    CollisionMesh& collision = w.meshes.emplace_back(mesh);
    dTriMeshDataID data = dGeomTriMeshDataCreate();
    w.mesh_data.push_back(data);
    collision.build(data);
    dGeomID geom = dCreateTriMesh(w.space, data, nullptr, nullptr, nullptr);
    dGeomSetData(geom, &collision);
    return geom;
}

void set_mass(dBodyID body, dGeomID geom, const Mesh& mesh) {
    dMass mass;
    dMassSetZero(&mass);
    const double volume = mesh.signed_volume();
    bool ok = false;
    if (volume > 1e-9) {
        dMassSetTrimesh(&mass, kDensity, geom);
        ok = mass.mass > 0 && std::isfinite(mass.mass) && mass.I[0] > 0 && mass.I[5] > 0 && mass.I[10] > 0;
        // The mesh is centred on its centroid; remove the residual offset ODE requires to be zero.
        if (ok) dMassTranslate(&mass, -mass.c[0], -mass.c[1], -mass.c[2]);
    }
    if (!ok) {  // open or inside-out mesh: inertia of its bounding box
        const Eigen::Vector3f s = mesh.bounds().sizes().cwiseMax(1e-3f);
        dMassSetBox(&mass, kDensity, s.x(), s.y(), s.z());
    }
    dBodySetMass(body, &mass);
}

}  // namespace

double support_penetration(const Scene& scene) {
    const double floor = scene.bin.floor_top();
    double worst = 0;
    for (const auto& obj : scene.objects)
        for (const auto& v : obj.mesh->vertices)
            worst = std::max(worst, floor - (obj.pose_world * v.cast<double>()).z());
    return worst;
}

namespace {

double lowest_point(const SceneObject& obj) {
    double lowest = std::numeric_limits<double>::infinity();
    for (const auto& v : obj.mesh->vertices) lowest = std::min(lowest, (obj.pose_world * v.cast<double>()).z());
    return lowest;
}

// Moves an object horizontally back inside the bin's inner walls where ODE's
// box-mesh contacts left it poking into a wall (only below the wall tops).
void push_inside_bin(const Bin& bin, SceneObject& obj) {
    const double hx = bin.inner_x / 2, hy = bin.inner_y / 2, top = bin.inner_z + bin.wall;
    double over_x = 0, under_x = 0, over_y = 0, under_y = 0;
    for (const auto& v : obj.mesh->vertices) {
        const Vec3d w = obj.pose_world * v.cast<double>();
        if (w.z() > top) continue;
        over_x = std::max(over_x, w.x() - hx);
        under_x = std::max(under_x, -hx - w.x());
        over_y = std::max(over_y, w.y() - hy);
        under_y = std::max(under_y, -hy - w.y());
    }
    obj.pose_world.translation().x() += under_x - over_x;
    obj.pose_world.translation().y() += under_y - over_y;
}

// The bodies a vertex may lie inside, and a query for how many of an object's vertices lie
// deeper than some depth inside them. The EmbreeScene is built only when a query has a
// vertex within the bodies' bounding box: a point outside every closed surface's box is
// outside it, and after a drop most objects have no vertex near the others at all.
class Obstacles {
public:
    explicit Obstacles(const EmbreeDevice& device) : scene_(device, true) {}

    void add(const Mesh& world_mesh, int32_t instance) {
        scene_.add_mesh(world_mesh, instance);
        for (const Vec3f& v : world_mesh.vertices) bounds_.extend(v);
    }

    // Vertices of obj pulled `depth` towards its centre that are still inside an obstacle.
    size_t count_deep(const SceneObject& obj, double depth) {
        if (bounds_.isEmpty()) return 0;
        // Padded like Embree's triangle boxes (core/ray_scene.cpp), so no crossing is missed.
        const float pad = 1e-6f * std::max(bounds_.min().cwiseAbs().maxCoeff(), bounds_.max().cwiseAbs().maxCoeff()) + 1e-9f;
        const Eigen::AlignedBox3f padded(bounds_.min().array() - pad, bounds_.max().array() + pad);
        const Vec3d centre = obj.pose_world.translation();
        size_t deep = 0;
        for (const auto& v : obj.mesh->vertices) {
            const Vec3d w = obj.pose_world * v.cast<double>();
            const Vec3d to_centre = centre - w;
            const double dist = to_centre.norm();
            const Vec3f pulled = (dist > depth ? Vec3d(w + depth * to_centre / dist) : centre).cast<float>();
            if (!padded.contains(pulled)) continue;
            if (!committed_) {
                scene_.commit();
                committed_ = true;
            }
            deep += scene_.contains(pulled);
        }
        return deep;
    }

private:
    EmbreeScene scene_;
    Eigen::AlignedBox3f bounds_;
    bool committed_ = false;
};

// Lifts objects, lowest first, out of the support and out of the objects
// already placed beneath them. Returns, per object, whether it was moved.
std::vector<bool> separate_objects(Scene& scene, const EmbreeDevice& device) {
    const double floor = scene.bin.floor_top();
    std::vector<size_t> order(scene.objects.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return lowest_point(scene.objects[a]) < lowest_point(scene.objects[b]);
    });
    std::vector<bool> placed(scene.objects.size(), false), moved(scene.objects.size(), false);
    const std::vector<Mesh> bin_parts = scene.bin.parts();
    constexpr double kLiftStep = 0.0005;
    constexpr int kMaxLiftSteps = 400;  // 20 cm: beyond that the drop itself failed
    for (size_t k : order) {
        SceneObject& obj = scene.objects[k];
        const Vec3d before = obj.pose_world.translation();
        const double sink = floor - lowest_point(obj);
        if (sink > 0) obj.pose_world.translation().z() += sink;
        if (scene.bin.present) push_inside_bin(scene.bin, obj);
        // What is already placed does not move while k is lifted: one scene for it.
        Obstacles below(device);
        for (size_t j = 0; j < scene.objects.size(); ++j)
            if (placed[j]) below.add(world_mesh(scene.objects[j]), int32_t(j + 1));
        for (const Mesh& part : bin_parts) below.add(part, kBinInstance);
        // Penetration is checked both ways: k's vertices inside the placed
        // bodies, and the placed objects' vertices (a sharp corner) inside k.
        auto penetrates = [&] {
            if (below.count_deep(obj, kMaxPenetration) > 0) return true;
            Obstacles lifted(device);
            lifted.add(world_mesh(obj), int32_t(k + 1));
            for (size_t j = 0; j < scene.objects.size(); ++j)
                if (placed[j] && lifted.count_deep(scene.objects[j], kMaxPenetration) > 0) return true;
            return false;
        };
        for (int step = 0; step < kMaxLiftSteps && penetrates(); ++step)
            obj.pose_world.translation().z() += kLiftStep;
        placed[k] = true;
        moved[k] = obj.pose_world.translation() != before;
    }
    return moved;
}

}  // namespace

size_t count_deep_vertices(const Scene& scene, size_t index, double depth, const EmbreeDevice& device,
                           const std::vector<bool>& against, bool include_bin) {
    Obstacles others(device);
    for (size_t b = 0; b < scene.objects.size(); ++b)
        if (b != index && against[b]) others.add(world_mesh(scene.objects[b]), int32_t(b + 1));
    if (include_bin)
        for (const Mesh& part : scene.bin.parts()) others.add(part, kBinInstance);
    return others.count_deep(scene.objects[index], depth);
}

const std::vector<std::string>& physics_messages() {
    t_ode_lines.clear();
    for (size_t i = 0; i < t_ode_messages.size(); ++i)
        t_ode_lines.push_back(t_ode_messages[i] + (t_ode_counts[i] > 1 ? " (" + std::to_string(t_ode_counts[i]) + " times)" : ""));
    return t_ode_lines;
}

namespace {

// The ODE part of the drop: the world, the steps until rest or the time limit, the rest
// poses, scene.settled and settle_time_s. ODE's quick-step solver shuffles constraints with
// a process-global random generator. Reseeding it per drop makes the result depend on the
// scene alone; the lock keeps concurrent contexts in one process from sharing it, and
// covers every ODE call of the drop (the world is destroyed inside it) and nothing else. It
// is the process's own: a fork() child never waits on one that a drop held at the fork.
ProcessLocal<std::mutex> g_ode_random_lock;

void run_ode(Scene& scene, const PhysicsParams& params) {
    std::lock_guard<std::mutex> lock(g_ode_random_lock.get());
    dRandSetSeed(0x0DE5EED);
    World w;
    w.world = dWorldCreate();
    w.space = dHashSpaceCreate(nullptr);
    w.contacts = dJointGroupCreate(0);
    dWorldSetGravity(w.world, 0, 0, -9.81);
    dWorldSetERP(w.world, 0.4);
    dWorldSetCFM(w.world, 1e-7);
    dWorldSetQuickStepNumIterations(w.world, 30);
    dWorldSetContactSurfaceLayer(w.world, 0.0002);
    dWorldSetLinearDamping(w.world, 0.002);
    dWorldSetAngularDamping(w.world, 0.01);

    dCreatePlane(w.space, 0, 0, 1, 0);
    // Bin walls collide as ODE boxes, thickened outwards so that a fast object
    // cannot tunnel through a thin wall within one step (the inner faces stay
    // put), and extended upwards so that a bouncing object stays in the bin.
    constexpr double kWallPadding = 0.05, kWallTop = 1.5;
    for (const Bin::Box& b : scene.bin.boxes()) {
        Vec3d size = 2 * b.half + kWallPadding * b.outward.cwiseAbs();
        Vec3d centre = b.centre + 0.5 * kWallPadding * b.outward;
        if (b.outward.z() == 0) {
            size.z() = kWallTop;
            centre.z() = kWallTop / 2;
        }
        dGeomID box = dCreateBox(w.space, size.x(), size.y(), size.z());
        dGeomSetPosition(box, centre.x(), centre.y(), centre.z());
    }

    std::vector<dBodyID> bodies;
    for (auto& obj : scene.objects) {
        dGeomID geom = add_trimesh(w, *obj.mesh);
        dBodyID body = dBodyCreate(w.world);
        set_mass(body, geom, *obj.mesh);
        dGeomSetBody(geom, body);
        const Vec3d p = obj.pose_world.translation();
        const Eigen::Quaterniond q(obj.pose_world.linear());
        dBodySetPosition(body, p.x(), p.y(), p.z());
        const dQuaternion dq = {q.w(), q.x(), q.y(), q.z()};
        dBodySetQuaternion(body, dq);
        bodies.push_back(body);
    }

    const int max_steps = int(std::ceil(params.time_limit_s / params.step_s));
    const int window = std::max(kRestStepsRequired, int(std::lround(kRestWindowS / params.step_s)));
    const double max_shift = params.rest_linear_velocity * window * params.step_s;
    const double max_turn = params.rest_angular_velocity * window * params.step_s;
    // Two unit quaternions differ by a rotation of at most max_turn where |q · q0| >= this.
    const double min_alignment = max_turn >= M_PI ? -1.0 : std::cos(0.5 * max_turn);
    // Each body's pose at the current window's start; whether every body has stayed near
    // its own so far in this window.
    std::vector<Vec3d> window_position(bodies.size());
    std::vector<Eigen::Quaterniond> window_orientation(bodies.size());
    auto start_window = [&]() {
        for (size_t i = 0; i < bodies.size(); ++i) {
            window_position[i] = position_of(bodies[i]);
            window_orientation[i] = orientation_of(bodies[i]);
        }
    };
    start_window();
    bool near_window_start = true;
    int quiet_steps = 0;
    bool still_over_window = false;
    int step = 0;
    for (; step < max_steps; ++step) {
        dSpaceCollide(w.space, &w, &near_callback);
        dWorldQuickStep(w.world, params.step_s);
        dJointGroupEmpty(w.contacts);
        bool quiet = true;
        for (size_t i = 0; i < bodies.size(); ++i) {
            const dBodyID b = bodies[i];
            const dReal* lv = dBodyGetLinearVel(b);
            const dReal* av = dBodyGetAngularVel(b);
            const double lin = std::sqrt(lv[0] * lv[0] + lv[1] * lv[1] + lv[2] * lv[2]);
            const double ang = std::sqrt(av[0] * av[0] + av[1] * av[1] + av[2] * av[2]);
            const Vec3d pos = position_of(b);
            if (!std::isfinite(lin) || !std::isfinite(ang) || !std::isfinite(pos.z()) || std::abs(pos.z()) > 100)
                throw Error(kPhysics, "drop simulation diverged at step " + std::to_string(step));
            if (lin > params.rest_linear_velocity || ang > params.rest_angular_velocity) quiet = false;
            if (near_window_start &&
                (!((pos - window_position[i]).norm() <= max_shift) ||
                 !(std::abs(orientation_of(b).dot(window_orientation[i])) >= min_alignment)))
                near_window_start = false;
        }
        quiet_steps = quiet ? quiet_steps + 1 : 0;
        if (quiet_steps >= kRestStepsRequired) break;
        if ((step + 1) % window == 0) {
            if ((still_over_window = near_window_start)) break;
            start_window();
            near_window_start = true;
        }
    }
    scene.settled = quiet_steps >= kRestStepsRequired || still_over_window;
    scene.settle_time_s = double(std::min(step + 1, max_steps)) * params.step_s;

    for (size_t i = 0; i < bodies.size(); ++i) {
        Iso3d pose = Iso3d::Identity();
        pose.linear() = orientation_of(bodies[i]).toRotationMatrix();
        pose.translation() = position_of(bodies[i]);
        scene.objects[i].pose_world = pose;
    }
}

}  // namespace

namespace {

std::string describe(const char* what, size_t object, const std::string& why) {
    return std::string("the drop refuses ") + what + " of object " + std::to_string(object + 1) + ": " + why;
}

}  // namespace

void check_droppable(const Scene& scene, const PhysicsParams& params) {
    if (!(params.step_s > 0 && params.step_s <= 0.1) || !(params.time_limit_s >= 0 && params.time_limit_s <= 1e4))
        throw Error(kPhysics, "the drop refuses step_s = " + format_number(params.step_s) + ", time_limit_s = " +
                                  format_number(params.time_limit_s) + " (need a step in (0, 0.1] s and a limit in [0, 1e4] s)");
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        const SceneObject& obj = scene.objects[i];
        if (!obj.mesh || obj.mesh->triangles.empty()) throw Error(kPhysics, describe("the mesh", i, "it has no triangle"));
        const Mesh& mesh = *obj.mesh;
        for (const auto& t : mesh.triangles)
            for (int k = 0; k < 3; ++k)
                if (t[k] < 0 || size_t(t[k]) >= mesh.vertices.size())
                    throw Error(kPhysics, describe("the mesh", i, "a triangle indexes vertex " + std::to_string(t[k]) +
                                                                     " of " + std::to_string(mesh.vertices.size())));
        double reach = 0;  // farthest vertex from the object's origin
        for (const Vec3f& v : mesh.vertices) {
            if (!v.allFinite()) throw Error(kPhysics, describe("the mesh", i, "a vertex coordinate is not finite"));
            reach = std::max(reach, double(v.cast<double>().norm()));
        }
        const double size = double(mesh.bounds().sizes().maxCoeff());
        if (!(size >= kMinDropMeshSize && reach <= kMaxMeshSize))
            throw Error(kPhysics, describe("the mesh", i, format_number(size) + " m across with a vertex " +
                                                              format_number(reach) + " m from its origin (need at least " +
                                                              format_number(kMinDropMeshSize) + " m across and every vertex within " +
                                                              format_number(kMaxMeshSize) + " m)"));
        const Eigen::Matrix3d r = obj.pose_world.linear();
        const Vec3d p = obj.pose_world.translation();
        if (!r.allFinite() || !p.allFinite())
            throw Error(kPhysics, describe("the pose", i, "it is not finite"));
        if (!((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-6 && r.determinant() > 0))
            throw Error(kPhysics, describe("the pose", i, "its rotation is not a rotation (scaled, sheared or mirrored)"));
        if (!(p.cwiseAbs().maxCoeff() <= kMaxDropDistance))
            throw Error(kPhysics, describe("the pose", i, "its position is more than " + format_number(kMaxDropDistance) +
                                                              " m from the world origin"));
    }
}

void simulate_drop(Scene& scene, const PhysicsParams& params, const EmbreeDevice& device) {
    check_droppable(scene, params);  // before ODE sees anything: no dError, no dDebug
    t_ode_messages.clear();
    t_ode_counts.clear();
    ensure_ode_ready();
    run_ode(scene, params);
    // The separation and the support check use Embree only: they run outside the ODE lock,
    // so a batch lane's check does not hold up another lane's drop.
    const std::vector<bool> moved = separate_objects(scene, device);
    // An object the separation moved may have been lifted off what it rested on; ODE's own
    // rest poses are supported. Only those are measured, and only as far as needed to tell
    // whether each is within kMaxSupportGap.
    if (std::find(moved.begin(), moved.end(), true) != moved.end()) {
        const std::vector<double> gaps = support_gaps(scene, device, 0.002, &moved, kMaxSupportGap);
        for (size_t i = 0; i < gaps.size(); ++i)
            if (moved[i] && gaps[i] > kMaxSupportGap) scene.settled = false;
    }
}

}  // namespace sgg::detail
