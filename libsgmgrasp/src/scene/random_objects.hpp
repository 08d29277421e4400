// Random objects: unions of a few random convex pieces, the shape randomisation of
// Tobin et al. 2018 ("Domain Randomization and Generative Models for Robotic Grasping"),
// which trained on such objects only and grasped unseen real objects. They are one
// procedural family (kRandomFamily) that no family split holds out.
#pragma once

#include <array>
#include <vector>

#include "core/mesh.hpp"
#include "core/rng.hpp"

namespace sgg::detail {

// The convex hull of `points` (at least four, not all in one plane) as a closed,
// outward-oriented mesh over the points on the hull. Throws Error(kInternal) when the
// points span no volume.
Mesh convex_hull(const std::vector<Vec3d>& points);

// One random object, in its canonical pose (not yet centred): 2 to 6 convex pieces
// (faceted hulls of random points, superellipsoids, boxes), each with its own size,
// aspect ratios and rotation, each overlapping one placed before it so the union is one
// connected solid; scaled so that its largest bounding-box extent is a uniform draw in
// [3, 20] cm. `params` = {largest extent, pieces, faceted, rounded, boxes}.
Mesh build_random_convex(Rng& rng, int detail, std::array<float, 8>& params);

}  // namespace sgg::detail
