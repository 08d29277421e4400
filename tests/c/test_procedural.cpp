// Tests of the procedural object families and their building blocks.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "core/error.hpp"
#include "expect_error.hpp"
#include "scene/procedural.hpp"

namespace sgg::detail {
namespace {

using sgg::test::expect_error;

constexpr double kPi = 3.14159265358979323846;

double largest_extent(const Mesh& mesh) { return mesh.bounds().sizes().maxCoeff(); }

ProceduralObject make(int32_t family, uint64_t seed, int32_t detail = 32) {
    Rng rng(seed);
    return make_procedural_object(family, rng, detail);
}

// Every family at several seeds and tessellations: a valid, centred, sized solid.
TEST(Procedural, EveryFamilyMakesValidCentredSolidsInItsSizeRange) {
    for (int32_t family = 0; family < kFamilyCount; ++family) {
        const FamilyInfo& info = family_info(family);
        for (int32_t detail : {8, 13, 32, 128}) {
            for (uint64_t seed = 0; seed < 12; ++seed) {
                SCOPED_TRACE(std::string(info.name) + " detail " + std::to_string(detail) + " seed " +
                             std::to_string(seed));
                const ProceduralObject object = make(family, seed, detail);
                const Mesh& mesh = object.mesh;
                EXPECT_EQ(object.family_id, family);
                const MeshCheck check = check_mesh(mesh);
                EXPECT_TRUE(check.closed) << check.boundary_edges << " boundary, " << check.nonmanifold_edges
                                          << " non-manifold edges";
                EXPECT_EQ(check.degenerate_triangles, 0u);
                EXPECT_GT(mesh.signed_volume(), 0.0);
                const double size = largest_extent(mesh);
                EXPECT_GE(size, info.min_size_m - 1e-6);
                EXPECT_LE(size, info.max_size_m + 1e-6);
                EXPECT_GE(size, 0.02 - 1e-6);
                EXPECT_LE(size, 0.30 + 1e-6);
                EXPECT_LT(mesh.volume_centroid().norm(), 1e-4);
                if (detail == 32) {
                    EXPECT_LE(mesh.triangle_count(), 4000u);
                }
            }
        }
    }
}

TEST(Procedural, FamilyRangesAreInsideTheGlobalRangeAndIdsMatch) {
    std::set<std::string> names;
    for (int32_t family = 0; family < kFamilyCount; ++family) {
        const FamilyInfo& info = family_info(family);
        EXPECT_EQ(info.id, family);
        EXPECT_TRUE(names.insert(info.name).second) << "duplicate name " << info.name;
        EXPECT_GE(info.min_size_m, 0.02f);
        EXPECT_LT(info.min_size_m, info.max_size_m);
        EXPECT_LE(info.max_size_m, 0.30f);
    }
}

// The sampled sizes spread over the family's range rather than sitting at one value.
TEST(Procedural, SizesSpreadOverTheFamilyRange) {
    for (int32_t family = 0; family < kFamilyCount; ++family) {
        const FamilyInfo& info = family_info(family);
        double smallest = 1e9, largest = 0;
        for (uint64_t seed = 0; seed < 40; ++seed) {
            const double size = largest_extent(make(family, 1000 + seed).mesh);
            smallest = std::min(smallest, size);
            largest = std::max(largest, size);
        }
        EXPECT_GT(largest - smallest, 0.3 * (info.max_size_m - info.min_size_m)) << info.name;
    }
}

TEST(Procedural, SameSeedGivesIdenticalMeshes) {
    for (int32_t family = 0; family < kFamilyCount; ++family) {
        const ProceduralObject a = make(family, 77), b = make(family, 77);
        ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size()) << family_info(family).name;
        ASSERT_EQ(a.mesh.triangles.size(), b.mesh.triangles.size());
        for (size_t i = 0; i < a.mesh.vertices.size(); ++i)
            ASSERT_EQ(a.mesh.vertices[i], b.mesh.vertices[i]) << family_info(family).name;
        for (size_t i = 0; i < a.mesh.triangles.size(); ++i) ASSERT_EQ(a.mesh.triangles[i], b.mesh.triangles[i]);
        EXPECT_EQ(a.params, b.params);
    }
}

TEST(Procedural, DifferentSeedsGiveDifferentObjects) {
    for (int32_t family = 0; family < kFamilyCount; ++family) {
        const ProceduralObject a = make(family, 1), b = make(family, 2);
        EXPECT_NE(a.params, b.params) << family_info(family).name;
        const bool same_vertices = a.mesh.vertices.size() == b.mesh.vertices.size() &&
                                   std::equal(a.mesh.vertices.begin(), a.mesh.vertices.end(), b.mesh.vertices.begin());
        EXPECT_FALSE(same_vertices) << family_info(family).name;
    }
}

TEST(Procedural, ParamsAfterTheDocumentedOnesAreZero) {
    // Spot checks of the table in procedural.hpp: count of parameters per family.
    const std::pair<int32_t, int> counts[] = {{0, 2}, {8, 1}, {13, 5}, {23, 1}, {39, 8}, {44, 8}, {48, 3}};
    for (const auto& [family, used] : counts) {
        const ProceduralObject object = make(family, 5);
        for (int i = 0; i < 8; ++i) {
            if (i < used)
                EXPECT_NE(object.params[i], 0.0f) << family_info(family).name << " param " << i;
            else
                EXPECT_EQ(object.params[i], 0.0f) << family_info(family).name << " param " << i;
        }
    }
}

TEST(Procedural, BallVolumeConvergesToTheSphereVolumeFromBelow) {
    const int32_t ball = 9;
    ASSERT_STREQ(family_info(ball).name, "ball");
    for (uint64_t seed = 0; seed < 5; ++seed) {
        double previous_error = 1.0;
        for (int32_t detail : {16, 32, 128}) {
            const ProceduralObject object = make(ball, seed, detail);
            const double r = object.params[0] / 2.0;
            const double exact = 4.0 / 3.0 * kPi * r * r * r;
            const double error = (exact - object.mesh.signed_volume()) / exact;
            EXPECT_GT(error, 0.0);  // inscribed polyhedron
            EXPECT_LT(error, previous_error / 3.5);
            previous_error = error;
            if (detail == 32) {
                EXPECT_LT(error, 0.025);
            }
            if (detail == 128) {
                EXPECT_LT(error, 0.002);
            }
            EXPECT_NEAR(largest_extent(object.mesh), 2 * r, 1e-6);
        }
    }
}

TEST(Procedural, BoxVolumeAndExtentsAreExact) {
    for (uint64_t seed = 0; seed < 5; ++seed) {
        const ProceduralObject cube = make(23, seed);
        const double edge = cube.params[0];
        EXPECT_NEAR(cube.mesh.signed_volume(), edge * edge * edge, 1e-6 * edge * edge * edge);
        const Eigen::Vector3f sizes = cube.mesh.bounds().sizes();
        for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(sizes[axis], edge, 1e-6);
        EXPECT_EQ(cube.mesh.triangle_count(), 12u);

        const ProceduralObject ruler = make(1, seed);
        const Eigen::Vector3f ruler_sizes = ruler.mesh.bounds().sizes();
        for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(ruler_sizes[axis], ruler.params[axis], 1e-6);
        EXPECT_NEAR(ruler.mesh.signed_volume(), double(ruler.params[0]) * ruler.params[1] * ruler.params[2], 1e-9);
    }
}

// Composites made of touching (not overlapping) boxes have the exact summed volume.
TEST(Procedural, UChannelVolumeIsTheSumOfItsWalls) {
    const ProceduralObject channel = make(31, 3);
    const double length = channel.params[0], width = channel.params[1], height = channel.params[2],
                 wall = channel.params[3];
    const double expected = length * (width * wall + 2 * wall * (height - wall));
    EXPECT_NEAR(channel.mesh.signed_volume(), expected, 1e-6 * expected);
}

// Vessels are hollow: far less material than the solid of their outer profile.
TEST(Procedural, CupIsHollow) {
    for (uint64_t seed = 0; seed < 5; ++seed) {
        const ProceduralObject cup = make(38, seed);
        const double rt = cup.params[0] / 2, rb = cup.params[1] / 2, h = cup.params[2];
        const double solid = kPi * h / 3 * (rt * rt + rt * rb + rb * rb);
        EXPECT_LT(cup.mesh.signed_volume(), 0.5 * solid);
        EXPECT_GT(cup.mesh.signed_volume(), 0.05 * solid);
    }
}

// The cup's wall is its outer frustum minus the inside: the side offset by `wall` at a
// right angle and the floor raised by `wall`. A revolved polygon has exactly
// n·sin(2π/n)/(2π) of the round solid's volume, so the match is exact.
TEST(Procedural, CupWallIsTheOuterFrustumMinusItsOffsetInside) {
    const int segments = 32;
    const double polygon_factor = segments * std::sin(2 * kPi / segments) / (2 * kPi);
    auto frustum = [](double r0, double r1, double h) { return kPi * h / 3 * (r0 * r0 + r0 * r1 + r1 * r1); };
    for (uint64_t seed = 0; seed < 5; ++seed) {
        const ProceduralObject cup = make(38, seed, segments);
        const double rt = cup.params[0] / 2, rb = cup.params[1] / 2, h = cup.params[2], wall = cup.params[3];
        const double side = std::hypot(rt - rb, h);
        // Inner side line: the outer one shifted by `wall` along its inward normal.
        const double r0 = rb - wall * h / side, z0 = wall * (rt - rb) / side;
        auto inner_radius = [&](double z) { return r0 + (z - z0) * (rt - rb) / h; };
        const double expected = polygon_factor * (frustum(rb, rt, h) - frustum(inner_radius(wall), inner_radius(h), h - wall));
        EXPECT_NEAR(cup.mesh.signed_volume(), expected, 1e-4 * expected);
    }
}

TEST(Procedural, CategoriesCoverAllSevenKinds) {
    std::set<ShapeCategory> seen;
    for (int32_t family = 0; family < kFamilyCount; ++family) seen.insert(family_info(family).category);
    EXPECT_EQ(seen.size(), 7u);
    EXPECT_EQ(family_info(kRandomFamily).category, ShapeCategory::kRandom);
    for (int32_t family = 0; family < kShapeFamilyCount; ++family)  // the split families
        EXPECT_NE(family_info(family).category, ShapeCategory::kRandom);
}

TEST(Procedural, RejectsOutOfRangeFamilyAndDetail) {
    for (int32_t bad : {-1, kFamilyCount}) {
        expect_error(kInvalidArgument, "family_id", [&] { family_info(bad); });
        Rng rng(1);
        EXPECT_THROW(make_procedural_object(bad, rng), Error);
    }
    for (int32_t bad : {kMinDetail - 1, kMaxDetail + 1}) {
        Rng rng(1);
        expect_error(kInvalidArgument, "detail", [&] { make_procedural_object(0, rng, bad); });
    }
}

// ---- Building blocks ---------------------------------------------------------------

TEST(ProceduralPrimitives, CylinderVolumeIsThePolygonAreaTimesHeight) {
    for (int segments : {8, 13, 32}) {
        const Mesh cylinder = make_cylinder(0.03, 0.1, segments);
        EXPECT_TRUE(check_mesh(cylinder).closed);
        const double polygon_area = 0.5 * segments * 0.03 * 0.03 * std::sin(2 * kPi / segments);
        EXPECT_NEAR(cylinder.signed_volume(), polygon_area * 0.1, 1e-9);
        EXPECT_EQ(cylinder.triangle_count(), size_t(4 * segments));
    }
}

TEST(ProceduralPrimitives, TorusVolumeApproachesPappus) {
    const double major = 0.04, minor = 0.01;
    const double exact = 2 * kPi * kPi * major * minor * minor;
    const Mesh torus = make_torus(major, minor, 2 * kPi, 128);
    EXPECT_TRUE(check_mesh(torus).closed);
    EXPECT_NEAR(torus.signed_volume(), exact, 0.005 * exact);
    // Half a torus with end caps: closed, half the volume.
    const Mesh half = make_torus(major, minor, kPi, 128);
    EXPECT_TRUE(check_mesh(half).closed);
    EXPECT_NEAR(half.signed_volume(), exact / 2, 0.005 * exact);
}

TEST(ProceduralPrimitives, ExtrudedSquareIsABox) {
    const Mesh prism = extrude({{-0.01, -0.02}, {0.01, -0.02}, {0.01, 0.02}, {-0.01, 0.02}}, 0.05);
    EXPECT_TRUE(check_mesh(prism).closed);
    EXPECT_NEAR(prism.signed_volume(), 0.02 * 0.04 * 0.05, 1e-10);
}

TEST(ProceduralPrimitives, SuperellipsoidTendsToItsBoundingBox) {
    // Small exponents square the shape off: the volume nears the box 8·rx·ry·rz.
    const Mesh boxy = make_superellipsoid(0.02, 0.03, 0.04, 0.1, 0.1, 64);
    EXPECT_TRUE(check_mesh(boxy).closed);
    EXPECT_EQ(check_mesh(boxy).degenerate_triangles, 0u);
    const double box = 8 * 0.02 * 0.03 * 0.04;
    EXPECT_GT(boxy.signed_volume(), 0.85 * box);
    EXPECT_LT(boxy.signed_volume(), box);
}

}  // namespace
}  // namespace sgg::detail
