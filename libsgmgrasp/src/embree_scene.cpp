#include "embree_scene.hpp"

#include <limits>
#include <string>

#include "error.hpp"

namespace sgg::detail {

EmbreeDevice::EmbreeDevice(int threads) {
    const std::string config = "threads=" + std::to_string(threads < 1 ? 1 : threads) +
                               ",set_affinity=0,start_threads=0";
    device_ = rtcNewDevice(config.c_str());
    if (!device_) throw Error(kInternal, "Embree device creation failed (rtcNewDevice)");
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

EmbreeScene::EmbreeScene(const EmbreeDevice& device) : device_(device.get()) {
    scene_ = rtcNewScene(device_);
    if (!scene_) throw Error(kInternal, "Embree scene creation failed (rtcNewScene)");
    // Robust mode avoids missed hits on shared edges of the procedural meshes.
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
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

bool EmbreeScene::contains(const Vec3f& p) const {
    // An oblique direction avoids grazing the axis-aligned faces of boxes.
    const Vec3f dir = Vec3f(0.5345225f, 0.6681531f, 0.5175492f).normalized();
    int crossings = 0;
    Vec3f origin = p;
    Hit hit;
    for (int guard = 0; guard < 256 && intersect(origin, dir, 1e-7f, 1e3f, hit); ++guard) {
        ++crossings;
        origin = origin + (hit.t + 1e-6f) * dir;
    }
    return crossings % 2 == 1;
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
