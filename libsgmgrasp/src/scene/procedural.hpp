// Procedural objects: 49 seeded shape families of household objects and tools (stand-ins
// for the 49 objects of the paper's rc_49 set), so that training and evaluation can
// be split by family, and one family of random objects (random_objects.hpp) for
// training only. Each family is a shape kind plus per-family parameter ranges.
//
// Every object is a closed, outward-oriented (CCW) mesh in metres, centred at its
// volume centroid, in a canonical pose (the physics drop randomises orientation).
// A composite (hammer, mug, ...) is the union of closed parts that may touch or
// overlap; each part is closed, so the combined mesh passes check_mesh, but its
// signed volume counts an overlap twice and hidden faces remain inside.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/mesh.hpp"
#include "core/rng.hpp"

namespace sgg::detail {

enum class ShapeCategory : int32_t { kThin, kSpherical, kCylindrical, kPolyhedral, kBulky, kTool, kRandom };

struct FamilyInfo {
    int32_t id;
    const char* name;
    ShapeCategory category;
    // Range of the largest bounding-box extent of this family's objects (metres),
    // always inside [0.02, 0.30].
    float min_size_m;
    float max_size_m;
};

// Family ids 0..48 are the shape families that family splits divide; 49 is the random
// objects, which no split holds out.
constexpr int32_t kShapeFamilyCount = 49;
constexpr int32_t kRandomFamily = 49;
constexpr int32_t kFamilyCount = 50;
constexpr int32_t kMinDetail = 8;
constexpr int32_t kMaxDetail = 128;  // sgg_config.procedural_detail's range is [kMinDetail, kMaxDetail]

// Throws Error(kInvalidArgument) unless 0 <= family_id < kFamilyCount.
const FamilyInfo& family_info(int32_t family_id);

struct ProceduralObject {
    Mesh mesh;                    // metres, closed, outward CCW, centred at its volume centroid
    int32_t family_id;
    std::array<float, 8> params;  // family-specific, see the table below; unused = 0
};

// Draws one object of `family_id` from `rng`. `detail` = segments around a full
// circle for curved shapes, in [kMinDetail, kMaxDetail] (odd values are rounded up
// to even so diameters are exact); at 32 every family stays under 4000 triangles. Same (family, rng state, detail) -> same bytes.
//
// Parameters (lengths in metres, angles in radians; listed in params[] order):
//  id name              category     params
//   0 disc              thin         diameter, thickness
//   1 ruler             thin         length, width, thickness
//   2 tile              thin         length, width, thickness
//   3 washer            thin         outer diameter, inner diameter, thickness
//   4 bangle            thin         outer diameter, tube diameter
//   5 stick             thin         length, width, thickness (stadium outline)
//   6 comb              thin         length, spine height, thickness, teeth, tooth length, tooth width
//   7 clothespin        thin         length, jaw width, jaw height, gap, spring radius, spring offset
//   8 small_ball        spherical    diameter
//   9 ball              spherical    diameter
//  10 ellipsoid         spherical    semi-axes x, y, z
//  11 egg               spherical    length, width, taper
//  12 dome              spherical    base diameter, height, sphere radius
//  13 pebble            spherical    semi-axes x, y, z, exponent latitude, exponent longitude
//  14 short_can         cylindrical  diameter, height, bevel
//  15 soda_can          cylindrical  diameter, height, neck height
//  16 rod               cylindrical  diameter, length
//  17 tube              cylindrical  outer diameter, inner diameter, length
//  18 bottle            cylindrical  height, diameter, neck diameter, shoulder height, neck length, cap height
//  19 capsule           cylindrical  length, diameter
//  20 cone              cylindrical  height, base radius
//  21 glue_bottle       cylindrical  body radius, body height, cap height, nozzle height
//  22 pen               cylindrical  diameter, length, tip length, clip length
//  23 cube              polyhedral   edge
//  24 bar               polyhedral   length, width, height
//  25 flat_block        polyhedral   length, width, height
//  26 hex_prism         polyhedral   corner-to-corner diameter, length
//  27 triangular_prism  polyhedral   side, length
//  28 square_frustum    polyhedral   base side, top/base ratio, height
//  29 wedge             polyhedral   length, height, tip height fraction, width
//  30 l_bracket         polyhedral   long leg, short leg, width, thickness
//  31 u_channel         polyhedral   length, width, height, wall thickness
//  32 milk_carton       bulky        side, body height, gable height, fin height
//  33 large_box         bulky        length, width, height
//  34 soap_bar          bulky        semi-axes x, y, z, exponent latitude, exponent longitude
//  35 donut             bulky        outer diameter, tube radius
//  36 bowl              bulky        diameter, height, wall, foot radius
//  37 mug               bulky        diameter, height, wall, bevel, handle radius, handle tube radius
//  38 cup               bulky        top diameter, bottom diameter, height, wall
//  39 vase              bulky        height, belly radius, base radius, belly height, neck radius,
//                                    neck height, lip radius, wall
//  40 bucket            bulky        top diameter, bottom diameter, height, wall, handle tube radius
//  41 hammer            tool         length, handle diameter, head length, head side, face length
//  42 screwdriver       tool         handle diameter, handle length, shaft diameter, shaft length,
//                                    tip length
//  43 pliers            tool         handle length, handle width, thickness, half opening angle,
//                                    jaw length, pivot radius
//  44 wrench            tool         bar length, bar width, thickness, jaw gap, jaw width, jaw length,
//                                    head base length, ring radius
//  45 spatula           tool         handle length, handle width, handle thickness, blade length,
//                                    blade width, blade thickness, blade corner radius
//  46 spoon             tool         handle length, handle width, handle thickness, bowl half-length,
//                                    bowl half-width, bowl half-thickness
//  47 knife             tool         handle length, handle width, handle thickness, blade length,
//                                    blade height, blade thickness
//  48 allen_key         tool         long leg, short leg, across-flats
//  49 random_convex     random       largest extent, pieces, faceted pieces, rounded pieces, boxes
ProceduralObject make_procedural_object(int32_t family_id, Rng& rng, int32_t detail = 32);

// ---- Building blocks (each returns a closed, outward-oriented mesh) ----------------

using Vec2d = Eigen::Vector2d;
// A profile in the (r, z) half-plane of a surface of revolution about the z axis.
using Profile = std::vector<Vec2d>;
// A polygon in the xy plane, counter-clockwise.
using Outline = std::vector<Vec2d>;

// Axis-aligned box with the given full extents, centred at the origin.
Mesh make_box(double size_x, double size_y, double size_z);
// Revolves an open profile about z. The profile starts and ends on the axis (r = 0,
// each becoming a single pole vertex with a triangle fan) and has r > 0 in between;
// the solid lies to its left (e.g. bottom pole -> outside -> top pole).
Mesh revolve(const Profile& profile, int segments, double start_angle = 0.0);
// Revolves a closed loop (r > 0 everywhere, counter-clockwise in the (r, z) plane)
// about z through `sweep` radians starting at angle -sweep/2; a partial sweep is
// closed by flat fan caps around the loop's centroid (the loop must be star-shaped
// about it).
Mesh revolve_loop(const Profile& loop, int segments, double sweep);
// Prism over a convex CCW outline, from z = -thickness/2 to +thickness/2.
Mesh extrude(const Outline& convex_outline, double thickness);
// Superellipsoid with semi-axes (rx, ry, rz): the point at latitude φ, longitude θ is
// (rx·c(φ)^e_lat·c(θ)^e_lon, ry·c(φ)^e_lat·s(θ)^e_lon, rz·s(φ)^e_lat) with signed powers
// of cos/sin, so 1, 1 is an ellipsoid and small exponents square it off. The poles
// (single vertices with triangle fans) lie on the z axis.
Mesh make_superellipsoid(double rx, double ry, double rz, double e_lat, double e_lon,
                         int segments);
Mesh make_sphere(double radius, int segments);
Mesh make_cylinder(double radius, double height, int segments);
// Torus about z with major radius `major` and tube radius `minor`, swept through
// `sweep` radians centred on +x (2π = full ring).
Mesh make_torus(double major, double minor, double sweep, int segments);

}  // namespace sgg::detail
