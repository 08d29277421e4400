// What a light sees of a view's scene, for the shadow tests of the renderers (stereo_render,
// colour_render): a rasterised view from the light (a shadow map of triangle ids), oriented
// like the cameras, over the part of space the cameras see. A point is lit if no triangle
// lies between it and the light. Every point of the segment to the light projects to the same
// place in the map, so the four texels around that place show what is in the way: where all
// four are clear of the segment (their own triangle, or triangles the library's exact test
// finds not crossing it) the point is lit; where all four are another mesh that the segment
// crosses, it is in shadow; where they are mixed (the edge of a shadow) one exact shadow ray
// through the EmbreeScene decides. The result agrees with a shadow ray per pixel (tested
// against the ray-traced renderer) except for occluders thinner than a texel.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/camera.hpp"
#include "core/isa.hpp"
#include "core/ray_scene.hpp"
#include "render/raster.hpp"

namespace sgg::detail {

// A shadow test starts this far off the surface (along its normal, towards the light) and
// ends this fraction short of the light, as a shadow ray would, to avoid self-hits.
constexpr double kShadowEpsilon = 1e-4;
// Shadow maps have about the cameras' angular resolution, and at most this many times
// their pixel count (a light far to the side sees the cameras' frustum small).
constexpr double kShadowMapMaxPixelRatio = 4.0;

class ShadowMap {
public:
    // The map of the light at `position` over the convex hull of `corners` (the left camera
    // frame), at about K's angular resolution, is drawn into `map` (the caller's, kept between
    // renders); it is read only while this object lives. Where the light is among what the
    // corners span there is no map, and every test traces its ray.
    ShadowMap(const EmbreeScene& scene, const SceneTriangles& triangles, const Vec3d& position,
              const Vec3d (&corners)[16], const Intrinsics& K, int threads, ShadeIsa isa, VisibilityBuffer& map);

    // p on triangle `own`, with unit normal n facing the light.
    bool lit(const Vec3d& p, const Vec3d& n, uint32_t own) const;

    // clear[i] = 1 where lit(point i, ., own[i]) is true for its first reason (the four
    // texels all show own[i] or nothing), found a row at a time; 0: lit must decide.
    void clear_row(const double* x, const double* y, const double* z, const uint32_t* own, size_t n, uint8_t* clear,
                   ShadeIsa isa) const;

private:
    bool ray_blocked(const Vec3d& origin, const Vec3d& to_light) const;

    const EmbreeScene& scene_;
    const SceneTriangles& triangles_;
    RasterView view_;
    VisibilityBuffer& map_;
    bool valid_ = false;
};

}  // namespace sgg::detail
