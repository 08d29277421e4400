#include "core/ray_scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "core/isa.hpp"
#include "core/ray_triangle.hpp"

namespace sgg::detail {

namespace {

// What ThreadSanitizer cannot see in Embree and TBB, which are not built with it (nothing
// without TSan). rtcCommitScene runs triangle_bounds on TBB's worker threads and returns
// when they are done, a fork and a join inside TBB: the commit states them, per geometry
// (what the caller wrote before the commit happens before each callback, each callback
// before the commit returns). rtcNewDevice fills the device's settings (std::string, so
// through libstdc++'s interceptors) that TBB's workers read later, handed over inside TBB:
// no code of ours runs in it, and TSan ignores what this thread does there.
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define SGG_TSAN_ANNOTATIONS 1
#endif
#endif
#if defined(__SANITIZE_THREAD__) || defined(SGG_TSAN_ANNOTATIONS)
extern "C" void __tsan_acquire(void* addr);
extern "C" void __tsan_release(void* addr);
void tsan_acquire(const void* token) { __tsan_acquire(const_cast<void*>(token)); }
void tsan_release(const void* token) { __tsan_release(const_cast<void*>(token)); }
extern "C" void __tsan_ignore_thread_begin();
extern "C" void __tsan_ignore_thread_end();
struct TsanIgnoreThisThread {
    TsanIgnoreThisThread() { __tsan_ignore_thread_begin(); }
    ~TsanIgnoreThisThread() { __tsan_ignore_thread_end(); }
};
#else
struct TsanIgnoreThisThread {
    TsanIgnoreThisThread() {}
};
void tsan_acquire(const void*) {}
void tsan_release(const void*) {}
#endif

}  // namespace

EmbreeDevice::EmbreeDevice(int threads) {
    // The kernel set is named explicitly (SGMGRASP_ISA, see isa.hpp), never left to Embree.
    const std::string config = "threads=" + std::to_string(threads < 1 ? 1 : threads) +
                               ",set_affinity=0,start_threads=0,isa=" + isa_choice().embree_name;
    {
        const TsanIgnoreThisThread embree_only;
        device_ = rtcNewDevice(config.c_str());
    }
    if (!device_) throw Error(kInternal, "Embree device creation failed (rtcNewDevice)");
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

namespace {

using Geometry = EmbreeScene::Geometry;


// Every triangle crossed by one ray (contains): the occlusion callback records each
// candidate hit and rejects it, so that traversal goes on to the next (coincident ones
// included). The marker in the context's filter slot tells the callback that it counts.
struct CrossingCount {
    RTCIntersectContext context;  // first member: the callbacks receive &context
    Vec3d direction;
    int winding = 0;
    bool ambiguous = false;
    std::vector<std::pair<unsigned, unsigned>> seen;  // (geometry, primitive), counted once each
};
void crossing_marker(const RTCFilterFunctionNArguments*) {}

// Closer than this (in barycentric coordinates, or in the cosine between ray and face) a
// crossing may be counted twice (an edge shared by two triangles) or missed.
constexpr double kEdgeTolerance = 1e-6;
constexpr double kGrazingTolerance = 1e-5;

struct Corners {
    Vec3d a, b, c;
};
Corners corners(const Geometry& g, unsigned prim) {
    const Eigen::Vector3i& t = g.mesh.triangles[prim];
    const std::vector<Vec3f>& v = g.mesh.vertices;
    return {v[size_t(t[0])].cast<double>(), v[size_t(t[1])].cast<double>(), v[size_t(t[2])].cast<double>()};
}

// Embree prunes its traversal with these boxes in float; padded by a few ulps, a triangle
// the library's own test hits is never pruned, whatever the kernel set's rounding.
void triangle_bounds(const RTCBoundsFunctionArguments* args) {
    const auto& g = *static_cast<const Geometry*>(args->geometryUserPtr);
    tsan_acquire(&g);
    const Eigen::Vector3i& t = g.mesh.triangles[args->primID];
    Vec3f lo = g.mesh.vertices[size_t(t[0])], hi = lo;
    for (int k = 1; k < 3; ++k) {
        lo = lo.cwiseMin(g.mesh.vertices[size_t(t[k])]);
        hi = hi.cwiseMax(g.mesh.vertices[size_t(t[k])]);
    }
    const float pad = 1e-6f * std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()) + 1e-9f;
    RTCBounds& b = *args->bounds_o;
    b.lower_x = lo.x() - pad;
    b.lower_y = lo.y() - pad;
    b.lower_z = lo.z() - pad;
    b.upper_x = hi.x() + pad;
    b.upper_y = hi.y() + pad;
    b.upper_z = hi.z() + pad;
    tsan_release(&g);
}

Vec3d lane_origin(RTCRayN* ray, unsigned n, unsigned i) {
    return Vec3d(RTCRayN_org_x(ray, n, i), RTCRayN_org_y(ray, n, i), RTCRayN_org_z(ray, n, i));
}
Vec3d lane_direction(RTCRayN* ray, unsigned n, unsigned i) {
    return Vec3d(RTCRayN_dir_x(ray, n, i), RTCRayN_dir_y(ray, n, i), RTCRayN_dir_z(ray, n, i));
}

// Closest hit: a hit replaces the current one if nearer, or as near with a lower
// (geometry, primitive), so the result does not depend on the order of the candidates.
void triangle_intersect(const RTCIntersectFunctionNArguments* args) {
    const auto& g = *static_cast<const Geometry*>(args->geometryUserPtr);
    const Corners tri = corners(g, args->primID);
    RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, args->N);
    RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, args->N);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1) continue;
        RayTriangleHit h;
        float& tfar = RTCRayN_tfar(ray, args->N, i);
        const float tnear = RTCRayN_tnear(ray, args->N, i);
        if (!ray_triangle(lane_origin(ray, args->N, i), lane_direction(ray, args->N, i), tri.a, tri.b, tri.c,
                          double(tnear), std::numeric_limits<double>::infinity(), h))
            continue;
        // Compared in float, as tfar holds it: a double t that rounds to the current tfar
        // is a tie, decided by the ids, not by which of the two came first.
        const float t = float(h.t);
        if (!(t >= tnear && t <= tfar)) continue;
        unsigned& geom = RTCHitN_geomID(hit, args->N, i);
        unsigned& prim = RTCHitN_primID(hit, args->N, i);
        const bool nearer = t < tfar || geom == RTC_INVALID_GEOMETRY_ID ||
                            std::make_pair(g.id, args->primID) < std::make_pair(geom, prim);
        if (!nearer) continue;
        const Vec3d n = (tri.b - tri.a).cross(tri.c - tri.a);
        tfar = t;
        geom = g.id;
        prim = args->primID;
        RTCHitN_u(hit, args->N, i) = float(h.u);
        RTCHitN_v(hit, args->N, i) = float(h.v);
        RTCHitN_Ng_x(hit, args->N, i) = float(n.x());
        RTCHitN_Ng_y(hit, args->N, i) = float(n.y());
        RTCHitN_Ng_z(hit, args->N, i) = float(n.z());
        RTCHitN_instID(hit, args->N, i, 0) = args->context->instID[0];
    }
}

void count_crossing(CrossingCount& count, const Geometry& g, unsigned prim, const Vec3d& origin, double t_far) {
    const Corners tri = corners(g, prim);
    RayTriangleHit h;
    if (!ray_triangle(origin, count.direction, tri.a, tri.b, tri.c, 0.0, t_far, h)) return;
    const auto key = std::make_pair(g.id, prim);
    if (std::find(count.seen.begin(), count.seen.end(), key) != count.seen.end()) return;
    count.seen.push_back(key);
    const Vec3d n = (tri.b - tri.a).cross(tri.c - tri.a);
    const double cosine = n.dot(count.direction) / std::max(n.norm(), 1e-300);
    if (std::min({h.u, h.v, 1.0 - h.u - h.v}) < kEdgeTolerance || std::abs(cosine) < kGrazingTolerance || h.t < 1e-6)
        count.ambiguous = true;
    count.winding += cosine > 0 ? 1 : -1;
}

// Occlusion: Embree marks a ray occluded by setting tfar to -inf.
void triangle_occluded(const RTCOccludedFunctionNArguments* args) {
    const auto& g = *static_cast<const Geometry*>(args->geometryUserPtr);
    const bool counting = g.count_crossings && args->context->filter == &crossing_marker;
    const Corners tri = corners(g, args->primID);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1) continue;
        float& tfar = RTCRayN_tfar(args->ray, args->N, i);
        if (counting) {
            count_crossing(*reinterpret_cast<CrossingCount*>(args->context), g, args->primID,
                           lane_origin(args->ray, args->N, i), double(tfar));
            continue;
        }
        RayTriangleHit h;
        if (ray_triangle(lane_origin(args->ray, args->N, i), lane_direction(args->ray, args->N, i), tri.a, tri.b,
                         tri.c, double(RTCRayN_tnear(args->ray, args->N, i)), double(tfar), h))
            tfar = -std::numeric_limits<float>::infinity();
    }
}

// A single ray with every field set: Embree's assertions (on in Debian's build) check them.
RTCRay make_ray(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) {
    if (!(origin.allFinite() && direction.allFinite() && direction.squaredNorm() > 0 && t_near >= 0 &&
          t_near <= t_far && !std::isnan(t_far)))
        throw Error(kInternal, "invalid ray (non-finite origin or direction, or an empty interval)");
    RTCRay ray;
    ray.org_x = origin.x();
    ray.org_y = origin.y();
    ray.org_z = origin.z();
    ray.dir_x = direction.x();
    ray.dir_y = direction.y();
    ray.dir_z = direction.z();
    ray.tnear = t_near;
    ray.tfar = t_far;
    ray.time = 0;
    ray.mask = 0xFFFFFFFFu;
    ray.id = 0;
    ray.flags = 0;
    return ray;
}

}  // namespace

EmbreeScene::EmbreeScene(const EmbreeDevice& device, bool inside_queries)
    : device_(device.get()), inside_queries_(inside_queries), lower_z_(std::numeric_limits<float>::infinity()) {
    scene_ = rtcNewScene(device_);
    if (!scene_) throw Error(kInternal, "Embree scene creation failed (rtcNewScene)");
    // A sample keeps its view's scene for later finger tests (sgg_sample_finger_test), perhaps
    // after its context, and so its EmbreeDevice, is gone: the scene holds its own reference.
    rtcRetainDevice(device_);
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);  // conservative box tests
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_MEDIUM);
}

EmbreeScene::~EmbreeScene() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
}

unsigned EmbreeScene::add_mesh(const Mesh& mesh, int32_t instance_id) {
    auto data = std::make_unique<Geometry>();
    data->mesh = mesh;
    data->instance = instance_id;
    data->id = unsigned(geometries_.size());
    data->count_crossings = inside_queries_;
    for (const Vec3f& v : mesh.vertices) lower_z_ = std::min(lower_z_, v.z());
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_USER);
    if (!geom) throw Error(kOutOfMemory, "Embree geometry creation failed (rtcNewGeometry)");
    rtcSetGeometryUserPrimitiveCount(geom, unsigned(mesh.triangles.size()));
    rtcSetGeometryUserData(geom, data.get());
    rtcSetGeometryBoundsFunction(geom, &triangle_bounds, nullptr);
    rtcSetGeometryIntersectFunction(geom, &triangle_intersect);
    rtcSetGeometryOccludedFunction(geom, &triangle_occluded);
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(scene_, geom, data->id);
    rtcReleaseGeometry(geom);
    geometries_.push_back(std::move(data));
    return geometries_.back()->id;
}

void EmbreeScene::commit() {
    for (const auto& g : geometries_) tsan_release(g.get());
    rtcCommitScene(scene_);
    for (const auto& g : geometries_) tsan_acquire(g.get());
}

bool EmbreeScene::intersect(const Vec3f& origin, const Vec3f& direction, float t_near,
                            float t_far, Hit& hit) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray = make_ray(origin, direction, t_near, t_far);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    hit.t = rh.ray.tfar;
    hit.normal = Vec3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
    hit.geom_id = rh.hit.geomID;
    hit.prim_id = rh.hit.primID;
    return true;
}

bool EmbreeScene::contains(const Vec3f& p) const {
    if (!inside_queries_) throw Error(kInternal, "EmbreeScene::contains on a scene built without inside_queries");
    // Oblique directions avoid grazing the axis-aligned faces of boxes.
    static const Vec3f directions[3] = {Vec3f(0.5345225f, 0.6681531f, 0.5175492f).normalized(),
                                        Vec3f(-0.6191451f, 0.3047721f, 0.7236215f).normalized(),
                                        Vec3f(0.2718281f, -0.8314159f, -0.4847213f).normalized()};
    int inside_votes = 0;
    for (int d = 0; d < 3; ++d) {
        CrossingCount count;
        rtcInitIntersectContext(&count.context);
        count.context.filter = &crossing_marker;
        count.direction = directions[d].cast<double>();
        RTCRay ray = make_ray(p, directions[d], 0.0f, 1e3f);
        rtcOccluded1(scene_, &count.context, &ray);
        const bool inside = count.winding != 0;
        if (!count.ambiguous) return inside;
        inside_votes += inside;
    }
    return inside_votes >= 2;  // every direction grazed something: the majority
}

bool EmbreeScene::occluded(const Vec3f& origin, const Vec3f& direction, float t_near,
                           float t_far) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray = make_ray(origin, direction, t_near, t_far);
    rtcOccluded1(scene_, &context, &ray);
    return ray.tfar < 0;  // set to -inf on a hit
}

}  // namespace sgg::detail
