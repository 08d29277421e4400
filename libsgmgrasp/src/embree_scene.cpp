#include "embree_scene.hpp"

#include <algorithm>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "error.hpp"

namespace sgg::detail {

EmbreeDevice::EmbreeDevice(int threads) {
    const std::string config = "threads=" + std::to_string(threads < 1 ? 1 : threads) +
                               ",set_affinity=0,start_threads=0";
    device_ = rtcNewDevice(config.c_str());
    if (!device_) throw Error(kInternal, "Embree device creation failed (rtcNewDevice)");
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

EmbreeScene::EmbreeScene(const EmbreeDevice& device, bool inside_queries)
    : device_(device.get()), inside_queries_(inside_queries) {
    scene_ = rtcNewScene(device_);
    if (!scene_) throw Error(kInternal, "Embree scene creation failed (rtcNewScene)");
    // Robust mode avoids missed hits on shared edges of the procedural meshes.
    rtcSetSceneFlags(scene_, inside_queries ? RTCSceneFlags(RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION)
                                            : RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_MEDIUM);
}

EmbreeScene::~EmbreeScene() { rtcReleaseScene(scene_); }

unsigned EmbreeScene::add_mesh(const Mesh& mesh, int32_t instance_id) {
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
        mesh.vertices.size()));
    auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
        mesh.triangles.size()));
    if (!vb || !ib) {
        rtcReleaseGeometry(geom);
        throw Error(kOutOfMemory, "Embree geometry buffer allocation failed");
    }
    for (size_t i = 0; i < mesh.vertices.size(); ++i)
        for (int k = 0; k < 3; ++k) vb[3 * i + k] = mesh.vertices[i][k];
    for (size_t i = 0; i < mesh.triangles.size(); ++i)
        for (int k = 0; k < 3; ++k) ib[3 * i + k] = unsigned(mesh.triangles[i][k]);
    rtcCommitGeometry(geom);
    const unsigned id = rtcAttachGeometry(scene_, geom);
    rtcReleaseGeometry(geom);
    if (instance_ids_.size() <= id) instance_ids_.resize(id + 1, -1);
    instance_ids_[id] = instance_id;
    return id;
}

void EmbreeScene::commit() { rtcCommitScene(scene_); }

bool EmbreeScene::intersect(const Vec3f& origin, const Vec3f& direction, float t_near,
                            float t_far, Hit& hit) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = origin.x();
    rh.ray.org_y = origin.y();
    rh.ray.org_z = origin.z();
    rh.ray.dir_x = direction.x();
    rh.ray.dir_y = direction.y();
    rh.ray.dir_z = direction.z();
    rh.ray.tnear = t_near;
    rh.ray.tfar = t_far;
    rh.ray.time = 0;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    hit.t = rh.ray.tfar;
    hit.normal = Vec3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
    hit.geom_id = rh.hit.geomID;
    hit.prim_id = rh.hit.primID;
    return true;
}

namespace {

// Every triangle crossed by one ray: the context filter sees each candidate hit, records it
// and rejects it, so that traversal goes on to the next (coincident ones included).
struct CrossingCount {
    RTCIntersectContext context;  // first member: Embree passes &context to the filter
    Vec3f direction;
    int winding = 0;
    bool ambiguous = false;
    std::vector<std::pair<unsigned, unsigned>> seen;  // (geometry, primitive), counted once each
};

// Closer than this (in barycentric coordinates, or in the cosine between ray and face) a
// crossing may be counted twice (an edge shared by two triangles) or missed.
constexpr float kEdgeTolerance = 1e-6f;
constexpr float kGrazingTolerance = 1e-5f;

void count_crossing(const RTCFilterFunctionNArguments* args) {
    auto* count = reinterpret_cast<CrossingCount*>(args->context);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1) continue;
        args->valid[i] = 0;  // keep traversing
        const unsigned geom = RTCHitN_geomID(args->hit, args->N, i), prim = RTCHitN_primID(args->hit, args->N, i);
        const auto key = std::make_pair(geom, prim);
        if (std::find(count->seen.begin(), count->seen.end(), key) != count->seen.end()) continue;
        count->seen.push_back(key);
        const Vec3f ng(RTCHitN_Ng_x(args->hit, args->N, i), RTCHitN_Ng_y(args->hit, args->N, i),
                       RTCHitN_Ng_z(args->hit, args->N, i));
        const float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
        const float cosine = ng.dot(count->direction) / std::max(ng.norm(), 1e-30f);
        if (std::min({u, v, 1.0f - u - v}) < kEdgeTolerance || std::abs(cosine) < kGrazingTolerance ||
            RTCRayN_tfar(args->ray, args->N, i) < 1e-6f)
            count->ambiguous = true;
        count->winding += cosine > 0 ? 1 : -1;
    }
}

}  // namespace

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
        count.context.filter = &count_crossing;
        count.direction = directions[d];
        RTCRay ray;
        ray.org_x = p.x();
        ray.org_y = p.y();
        ray.org_z = p.z();
        ray.dir_x = count.direction.x();
        ray.dir_y = count.direction.y();
        ray.dir_z = count.direction.z();
        ray.tnear = 0.0f;
        ray.tfar = 1e3f;
        ray.time = 0;
        ray.mask = 0xFFFFFFFFu;
        ray.id = 0;
        ray.flags = 0;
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
    rtcOccluded1(scene_, &context, &ray);
    return ray.tfar < 0;  // Embree sets tfar to -inf on a hit
}

}  // namespace sgg::detail
