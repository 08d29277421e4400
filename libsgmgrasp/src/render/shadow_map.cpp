#include "render/shadow_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/ray_triangle.hpp"
#include "render/shade_rows.hpp"

namespace sgg::detail {

ShadowMap::ShadowMap(const EmbreeScene& scene, const SceneTriangles& triangles, const Vec3d& position,
                     const Vec3d (&corners)[16], const Intrinsics& K, int threads, ShadeIsa isa, VisibilityBuffer& map)
    : scene_(scene), triangles_(triangles), map_(map) {
    view_.origin = position;
    double u_lo = std::numeric_limits<double>::infinity(), u_hi = -u_lo, v_lo = u_lo, v_hi = -u_lo;
    for (const Vec3d& corner : corners) {
        const Vec3d q = corner - position;
        if (!(q.z() > kRasterNear)) return;  // the light is among what the cameras see: no map
        u_lo = std::min(u_lo, q.x() / q.z());
        u_hi = std::max(u_hi, q.x() / q.z());
        v_lo = std::min(v_lo, q.y() / q.z());
        v_hi = std::max(v_hi, q.y() / q.z());
    }
    double focal = std::max(K.fx, K.fy);
    const double cap = kShadowMapMaxPixelRatio * double(K.width) * double(K.height);
    const double texels = (u_hi - u_lo) * (v_hi - v_lo) * focal * focal;
    if (texels > cap) focal *= std::sqrt(cap / texels);
    view_.fx = view_.fy = focal;
    view_.width = int32_t(std::ceil((u_hi - u_lo) * focal)) + 3;
    view_.height = int32_t(std::ceil((v_hi - v_lo) * focal)) + 3;
    view_.cx = 1.0 - u_lo * focal;
    view_.cy = 1.0 - v_lo * focal;
    rasterize(triangles_, view_, 0.0, 0.0, threads, map_, isa);
    valid_ = true;
}

bool ShadowMap::lit(const Vec3d& p, const Vec3d& n, uint32_t own) const {
    const Vec3d origin = p + kShadowEpsilon * n, to_light = view_.origin - p;
    size_t x0, y0;
    if (!valid_ || !texel_of(view_, p, x0, y0)) return !ray_blocked(origin, to_light);
    // The four texels around the projection: each shows a triangle that is clear of the
    // segment to the light, or one of another mesh whose plane the segment crosses.
    const size_t w = size_t(view_.width);
    const uint32_t around[4] = {map_.triangle[y0 * w + x0], map_.triangle[y0 * w + x0 + 1],
                                map_.triangle[(y0 + 1) * w + x0], map_.triangle[(y0 + 1) * w + x0 + 1]};
    const uint32_t own_geometry = triangles_.geometry[own];
    int clear = 0, in_front = 0;
    for (uint32_t t : around) {
        if (t == kNoTriangle || t == own) {
            ++clear;
            continue;
        }
        RayTriangleHit hit;
        const Vec3d& a = triangles_.a[t];
        if (ray_triangle(origin, to_light, a, triangles_.b[t], triangles_.c[t], 0.0, 1.0 - kShadowEpsilon, hit))
            return false;
        if (triangles_.geometry[t] == own_geometry) {
            ++clear;
            continue;
        }
        const Vec3d& nt = triangles_.normal[t];
        const double crossing = nt.dot(a - origin) / nt.dot(to_light);  // the segment meets t's plane here
        if (crossing > 0 && crossing < 1.0 - kShadowEpsilon) ++in_front;
        else ++clear;
    }
    // All clear: lit. Another surface in front at all four, finer than the texels
    // (its triangle at the projection itself was not sampled): in its shadow. Mixed:
    // the edge of a shadow, traced exactly.
    if (clear == 4) return true;
    if (in_front == 4) return false;
    return !ray_blocked(origin, to_light);
}

void ShadowMap::clear_row(const double* x, const double* y, const double* z, const uint32_t* own, size_t n, uint8_t* clear,
               ShadeIsa isa) const {
    if (valid_) clear_texels_row(view_, map_.triangle.data(), x, y, z, own, n, clear, isa);
    else std::fill_n(clear, n, uint8_t(0));
}

bool ShadowMap::ray_blocked(const Vec3d& origin, const Vec3d& to_light) const {
    return scene_.occluded(origin.cast<float>(), to_light.cast<float>(), 0.0f, float(1.0 - kShadowEpsilon));
}

}  // namespace sgg::detail
