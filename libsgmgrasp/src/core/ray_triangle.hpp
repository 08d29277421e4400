// The library's own ray-triangle test. Embree's kernel sets (SSE4.2, AVX, AVX2, AVX-512)
// round differently, so a hit distance, or a hit at all on a shared edge, could depend on
// the CPU; every geometric result the outputs use is computed here instead, in double
// precision and with no FMA contraction (the build passes -ffp-contract=off), so that it
// is the same bytes for one build on any x86-64 CPU. Embree only proposes candidates.
#pragma once

#include <cmath>

#include "core/mesh.hpp"

namespace sgg::detail {

struct RayTriangleHit {
    double t;     // distance along the ray, in units of |direction|
    double u, v;  // barycentric: point = (1 - u - v) a + u b + v c
};

// Möller–Trumbore with inclusive edges (a ray through an edge shared by two triangles hits
// both, so nothing slips between them) and an inclusive interval [t_near, t_far].
inline bool ray_triangle(const Vec3d& origin, const Vec3d& direction, const Vec3d& a, const Vec3d& b,
                         const Vec3d& c, double t_near, double t_far, RayTriangleHit& hit) {
    const Vec3d e1 = b - a, e2 = c - a;
    const Vec3d p = direction.cross(e2);
    const double det = e1.dot(p);
    if (det == 0.0 || !std::isfinite(det)) return false;  // parallel to the plane, or degenerate
    const double inv = 1.0 / det;
    const Vec3d s = origin - a;
    const double u = s.dot(p) * inv;
    if (!(u >= 0.0 && u <= 1.0)) return false;
    const Vec3d q = s.cross(e1);
    const double v = direction.dot(q) * inv;
    if (!(v >= 0.0 && u + v <= 1.0)) return false;
    const double t = e2.dot(q) * inv;
    if (!(t >= t_near && t <= t_far)) return false;
    hit = RayTriangleHit{t, u, v};
    return true;
}

}  // namespace sgg::detail
