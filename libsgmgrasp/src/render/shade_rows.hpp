// The renderer's per-pixel arithmetic a row of pixels at a time: where the camera rays meet
// their triangles, the support's texture, the projector's pattern, the shadow map's clear
// case, the diffuse radiance, the highlight and the sensor's response. Each exists as a plain
// loop over the scalar arithmetic (Eigen's, SupportTexture::at, Projector::pattern_at,
// texel_of, diffuse_radiance, specular_highlight, sensor_response) and in AVX2, four or
// eight pixels a step (with gathers); the rows where 16 lanes pay also in AVX-512. The vector
// code performs the same IEEE operations in the same order (no fused multiply-add: the
// library builds with -ffp-contract=off), so all give bit-identical results (tested) and the
// images do not depend on the CPU; only speed does.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/isa.hpp"
#include "render/projector.hpp"
#include "render/raster.hpp"
#include "render/shading.hpp"
#include "scene/scene.hpp"

namespace sgg::detail {

// The rays of one image row that hit a triangle: ray i leaves `origin` along
// d = (ray_x[column[i]], ray_y, 1) and meets the plane of triangle[i] at depth z (along the
// optical axis: d has z = 1). The triangles' planes are n.p = offset with unit normals n.
struct RowRays {
    Vec3d origin;
    const double* ray_x;             // per image column
    double ray_y;
    const Vec3d* unit_normals;       // per triangle
    const double* plane_numerators;  // per triangle: offset - n.origin, so z = numerator / n.d
    Vec3d light;                     // the projector's position, for faces_light
};

// Where they meet, as arrays of the row's hits: the point origin + z d and the unit normal
// facing the camera (n, or -n where n.d > 0) in double, for the shadow tests, and in float,
// for the shading; the depth z in float; whether the point faces the light (normal . (light
// - point) > 0).
struct RowPoints {
    double *x, *y, *z, *nx, *ny, *nz;
    float *xf, *yf, *zf, *nxf, *nyf, *nzf;
    float* depth;
    uint8_t* faces_light;
};

// The hits i < n of one row (their columns and triangles) into `out`.
void ray_hits_row(const RowRays& rays, const int* column, const uint32_t* triangle, size_t n, const RowPoints& out,
                  ShadeIsa isa);

// A triangle's entry in the albedo table of albedo_row where its material takes the
// support's texture instead of a constant albedo (those are in [0, 1]).
constexpr float kTexturedAlbedo = -1.0f;

// n hits of one row (left camera frame) and what gives their albedo: per triangle its
// material's albedo, or kTexturedAlbedo for the support's texture at the point's world x, y.
struct AlbedoRow {
    const float *x, *y, *z;
    const uint32_t* triangle;
    size_t n;
    const float* triangle_albedo;       // per triangle
    const SupportTexture* texture;      // for the textured ones
    Eigen::Affine3f world_from_camera;  // the texture's frame
};

// out[i] = triangle_albedo[triangle[i]], or where that is kTexturedAlbedo,
// texture.at(w.x, w.y) with w = world_from_camera * (x[i], y[i], z[i]) as Eigen computes it.
void albedo_row(const AlbedoRow& row, float* out, ShadeIsa isa);

// out[i] = projector.pattern_at((x[i], y[i], z[i])) for i < n (left camera frame).
void pattern_row(const Projector& projector, const float* x, const float* y, const float* z, size_t n, float* out,
                 ShadeIsa isa);

// n visible points, as arrays (the renderer's row of hits).
struct SurfaceRow {
    const float *x, *y, *z;        // the point, left camera frame
    const float *nx, *ny, *nz;     // its unit normal, facing the camera
    const float *pattern, *second_cosine, *albedo;  // as in SurfacePoint; the albedo to shade with
    size_t n;
};

// out[i] = diffuse_radiance(point i, albedo[i], projector, settings) for i < row.n.
void diffuse_radiance_row(const SurfaceRow& row, const Projector& projector, const RenderSettings& settings,
                          float* out, ShadeIsa isa);

// n visible points of specular materials, as arrays: what specular_highlight reads.
struct HighlightRow {
    const float *x, *y, *z;     // the point, left camera frame
    const float *nx, *ny, *nz;  // its unit normal, facing the camera
    const double* ray_x;        // its camera ray (ray_x[i], ray_y, 1): the view direction is its reverse
    double ray_y;
    const float* pattern;                 // as in SurfacePoint
    const float *specular, *exponent;     // its material's
    size_t n;
};

// out[i] = specular_highlight(point i, its material, projector) for i < row.n, the view
// direction being the camera ray's, normalised in double (as the renderer sets
// SurfacePoint::view). The AVX2 row calls std::pow lane by lane: the power is libm's either way.
void specular_row(const HighlightRow& row, const Projector& projector, float* out, ShadeIsa isa);

// Where p (left camera frame) projects into `view`'s texels: false behind the view or where
// the four texels around the projection are not all inside; else (x0, y0), the top left of
// the four. The shadow map's test (shadow_map.cpp) and clear_texels_row share it.
inline bool texel_of(const RasterView& view, const Vec3d& p, size_t& x0, size_t& y0) {
    const Vec3d q = p - view.origin;
    const double u = view.fx * q.x() / q.z() + view.cx, v = view.fy * q.y() / q.z() + view.cy;
    if (!(q.z() > kRasterNear) ||
        !(u >= 0 && v >= 0 && u < double(view.width - 1) && v < double(view.height - 1)))
        return false;
    x0 = size_t(u);
    y0 = size_t(v);
    return true;
}

// The shadow map's clear case for the points (x[i], y[i], z[i]) on triangles own[i], i < n:
// clear[i] = 1 where texel_of(view, point i) holds and the four texels of `map` (view-sized
// triangle ids) around it all show own[i] or no triangle, else 0.
void clear_texels_row(const RasterView& view, const uint32_t* map, const double* x, const double* y, const double* z,
                      const uint32_t* own, size_t n, uint8_t* clear, ShadeIsa isa);

// out[i] = sensor_response(radiance[i], first_index + i, settings) for i < n.
void sensor_response_row(const float* radiance, uint64_t first_index, size_t n, const RenderSettings& settings,
                         uint8_t* out, ShadeIsa isa);

// out[i] = colour_response(radiance[i], first_index + i, exposure, settings) for i < n.
void colour_response_row(const float* radiance, uint64_t first_index, size_t n, double exposure,
                         const RenderSettings& settings, uint8_t* out, ShadeIsa isa);

}  // namespace sgg::detail
