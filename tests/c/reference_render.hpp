// The renderer as it was before the rasteriser: Embree ray packets for primary
// visibility and for the shadows of the projector and the room light, one ray per pixel
// and light. The shading and the sensor model are the library's own (surface_radiance,
// sensor_response), so only visibility and shadows differ. Kept for the tests as the plain reference the rasterised renderer must agree
// with (depth, mask, projector shadows).
#pragma once

#include <embree3/rtcore.h>

#include "render/stereo_render.hpp"

#include <algorithm>
#include <cmath>

#include "core/parallel.hpp"

namespace sgg::reference_render {

using namespace sgg::detail;

namespace ray_traced {

constexpr int kBlock = 4;           // 4x4 pixels = one 16-ray packet
constexpr int kBandRows = 8;        // rows per parallel task
constexpr float kShadowEpsilon = 1e-4f;

struct Camera {
    Vec3f origin;
    float fx, fy, cx, cy;
};

// Fills lane i of a shadow-ray packet from a surface point (offset along its
// normal to avoid self-hits) towards a light at `target`, stopping just short of it.
inline void set_shadow_lane(RTCRay16& ray, int i, const Vec3f& point, const Vec3f& normal, const Vec3f& target) {
    const Vec3f to_target = target - point;
    const float dist = to_target.norm();
    const Vec3f dir = to_target / dist;
    const Vec3f o = point + kShadowEpsilon * normal;
    ray.org_x[i] = o.x();
    ray.org_y[i] = o.y();
    ray.org_z[i] = o.z();
    ray.dir_x[i] = dir.x();
    ray.dir_y[i] = dir.y();
    ray.dir_z[i] = dir.z();
    ray.tnear[i] = 0.0f;
    ray.tfar[i] = dist * (1.0f - kShadowEpsilon);
    ray.time[i] = 0.0f;
    ray.mask[i] = 0xFFFFFFFFu;
    ray.id[i] = unsigned(i);
    ray.flags[i] = 0;
}

// Fills every lane of a shadow packet with a valid zero-length ray at the origin. Embree's
// non-AVX-512 kernels read the inactive lanes too (and Debian's build asserts that they
// hold valid rays), so no lane may keep what the stack held.
inline void clear_shadow_packet(RTCRay16& ray) {
    for (int i = 0; i < 16; ++i) {
        ray.org_x[i] = ray.org_y[i] = ray.org_z[i] = 0.0f;
        ray.dir_x[i] = ray.dir_y[i] = 0.0f;
        ray.dir_z[i] = 1.0f;
        ray.tnear[i] = ray.tfar[i] = 0.0f;
        ray.time[i] = 0.0f;
        ray.mask[i] = 0xFFFFFFFFu;
        ray.id[i] = unsigned(i);
        ray.flags[i] = 0;
    }
}

// Traces the valid lanes of a shadow packet and zeroes `light[i]` where the
// path to the light is blocked.
inline void apply_shadows(RTCScene scene, int valid[16], RTCRay16& ray, float light[16]) {
    if (std::none_of(valid, valid + 16, [](int v) { return v != 0; })) return;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    rtcOccluded16(valid, scene, &context, &ray);
    for (int i = 0; i < 16; ++i)
        if (valid[i] && ray.tfar[i] < 0) light[i] = 0.0f;  // Embree sets tfar to -inf on a hit
}

// Per-lane shading inputs gathered from the primary-ray packet.
struct Lanes {
    bool hit[16];
    Vec3f point[16], normal[16], view[16];
    float pattern[16];
    unsigned geom[16];
    float t[16];
};

class StereoRenderer {
public:
    StereoRenderer(const EmbreeScene& scene, const SurfaceMaterials& materials,
                   const Projector& projector, const RenderSettings& settings)
        : scene_(scene), materials_(materials), projector_(projector), s_(settings) {}

    // Radiance of 16 rays through (u, v) sample positions of a 4x4 block. Also
    // returns depth and instance when requested (centre rays of the left camera).
    void trace_block(const Camera& cam, int x0, int y0, float ox, float oy, float radiance[16],
                     float* depth, uint8_t* instance) const {
        const auto& K = s_.intrinsics;
        alignas(64) int valid[16];
        alignas(64) RTCRayHit16 rh;
        for (int i = 0; i < 16; ++i) {
            const int x = x0 + (i & 3), y = y0 + (i >> 2);
            valid[i] = (x < K.width && y < K.height) ? -1 : 0;
            Vec3f d((float(x) + ox - cam.cx) / cam.fx, (float(y) + oy - cam.cy) / cam.fy, 1.0f);
            d.normalize();
            rh.ray.org_x[i] = cam.origin.x();
            rh.ray.org_y[i] = cam.origin.y();
            rh.ray.org_z[i] = cam.origin.z();
            rh.ray.dir_x[i] = d.x();
            rh.ray.dir_y[i] = d.y();
            rh.ray.dir_z[i] = d.z();
            rh.ray.tnear[i] = 0.0f;
            rh.ray.tfar[i] = std::numeric_limits<float>::infinity();
            rh.ray.time[i] = 0.0f;
            rh.ray.mask[i] = 0xFFFFFFFFu;
            rh.ray.id[i] = unsigned(i);
            rh.ray.flags[i] = 0;
            rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
        }
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        rtcIntersect16(valid, scene_.get(), &context, &rh);

        Lanes lanes;
        alignas(64) int shadow_valid[16];
        alignas(64) RTCRay16 shadow;
        clear_shadow_packet(shadow);
        const Vec3f proj = projector_.position();
        for (int i = 0; i < 16; ++i) {
            shadow_valid[i] = 0;
            lanes.hit[i] = valid[i] && rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
            lanes.pattern[i] = 0.0f;
            if (!lanes.hit[i]) continue;
            const Vec3f d(rh.ray.dir_x[i], rh.ray.dir_y[i], rh.ray.dir_z[i]);
            Vec3f n(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]);
            n.normalize();
            if (n.dot(d) > 0) n = -n;  // shade the side that faces the camera
            const float t = rh.ray.tfar[i];
            const Vec3f p = cam.origin + t * d;
            lanes.point[i] = p;
            lanes.normal[i] = n;
            lanes.view[i] = -d;
            lanes.geom[i] = rh.hit.geomID[i];
            lanes.t[i] = t * d.z();
            const float pattern = projector_.pattern_at(p);
            const Vec3f to_proj = proj - p;
            if (pattern > 0 && n.dot(to_proj) > 0) {
                lanes.pattern[i] = pattern;
                set_shadow_lane(shadow, i, p, n, proj);
                shadow_valid[i] = -1;
            }
        }
        apply_shadows(scene_.get(), shadow_valid, shadow, lanes.pattern);  // projector shadows
        float second_lit[16];
        shade_second_light(lanes, second_lit);

        for (int i = 0; i < 16; ++i) {
            if (!lanes.hit[i]) {
                radiance[i] = 0.0f;
                if (depth) depth[i] = 0.0f;
                if (instance) instance[i] = 0;
                continue;
            }
            radiance[i] = surface_radiance(SurfacePoint{lanes.point[i], lanes.normal[i], lanes.view[i], lanes.geom[i],
                                                       lanes.pattern[i], second_lit[i]},
                                          materials_, projector_, s_);
            if (depth) depth[i] = lanes.t[i];
            if (instance) instance[i] = uint8_t(scene_.instance_of(lanes.geom[i]));
        }
    }

    void render(StereoImages& out) const {
        const auto& K = s_.intrinsics;
        const size_t n = size_t(K.width) * size_t(K.height);
        out.left.assign(n, 0);
        out.right.assign(n, 0);
        out.depth_gt.assign(n, 0.0f);
        out.mask.assign(n, 0);
        const Camera left{Vec3f::Zero(), float(K.fx), float(K.fy), float(K.cx), float(K.cy)};
        const Camera right{Vec3f(float(K.baseline), 0, 0), float(K.fx), float(K.fy), float(K.cx), float(K.cy)};
        const int bands = (K.height + kBandRows - 1) / kBandRows;
        parallel_for(bands, s_.threads, [&](int band) {
            const int y_begin = band * kBandRows, y_end = std::min(K.height, y_begin + kBandRows);
            for (int y0 = y_begin; y0 < y_end; y0 += kBlock)
                for (int x0 = 0; x0 < K.width; x0 += kBlock) {
                    render_block(left, 0, x0, y0, out.left.data(), out.depth_gt.data(), out.mask.data());
                    render_block(right, 1, x0, y0, out.right.data(), nullptr, nullptr);
                }
        });
    }

private:
    void render_block(const Camera& cam, int camera_index, int x0, int y0, uint8_t* image,
                      float* depth_img, uint8_t* mask_img) const {
        const auto& K = s_.intrinsics;
        float radiance[16], depth[16], sum[16] = {};
        uint8_t instance[16];
        const int ss = s_.supersampling;
        // The centre rays give depth and mask; with supersampling the radiance
        // is the mean over a stratified ss x ss grid inside the pixel.
        trace_block(cam, x0, y0, 0.0f, 0.0f, radiance, depth_img ? depth : nullptr,
                    mask_img ? instance : nullptr);
        if (ss > 1) {
            for (int sy = 0; sy < ss; ++sy)
                for (int sx = 0; sx < ss; ++sx) {
                    float r[16];
                    trace_block(cam, x0, y0, (float(sx) + 0.5f) / float(ss) - 0.5f,
                                (float(sy) + 0.5f) / float(ss) - 0.5f, r, nullptr, nullptr);
                    for (int i = 0; i < 16; ++i) sum[i] += r[i];
                }
            for (int i = 0; i < 16; ++i) radiance[i] = sum[i] / float(ss * ss);
        }
        for (int i = 0; i < 16; ++i) {
            const int x = x0 + (i & 3), y = y0 + (i >> 2);
            if (x >= K.width || y >= K.height) continue;
            const size_t idx = size_t(y) * size_t(K.width) + size_t(x);
            image[idx] = sensor_response(
                radiance[i], uint64_t(camera_index) * uint64_t(K.width) * uint64_t(K.height) + idx, s_);
            if (depth_img) depth_img[idx] = depth[i];
            if (mask_img) mask_img[idx] = instance[i];
        }
    }

    void shade_second_light(const Lanes& lanes, float lit[16]) const {
        for (int i = 0; i < 16; ++i) lit[i] = 0.0f;
        if (!s_.second_light) return;
        alignas(64) int valid[16];
        alignas(64) RTCRay16 ray;
        clear_shadow_packet(ray);
        const Vec3f light = s_.second_light_position.cast<float>();
        for (int i = 0; i < 16; ++i) {
            valid[i] = 0;
            if (!lanes.hit[i]) continue;
            const Vec3f to_light = light - lanes.point[i];
            const float cosine = lanes.normal[i].dot(to_light) / to_light.norm();
            if (cosine <= 0) continue;
            lit[i] = cosine;
            set_shadow_lane(ray, i, lanes.point[i], lanes.normal[i], light);
            valid[i] = -1;
        }
        apply_shadows(scene_.get(), valid, ray, lit);
    }

    const EmbreeScene& scene_;
    const SurfaceMaterials& materials_;
    const Projector& projector_;
    const RenderSettings& s_;
};

}  // namespace ray_traced

inline void render_stereo_ray_traced(const EmbreeScene& scene, const SurfaceMaterials& materials,
                                     const Projector& projector, const RenderSettings& settings, StereoImages& out) {
    ray_traced::StereoRenderer(scene, materials, projector, settings).render(out);
}

}  // namespace sgg::reference_render
