// Tests of the random objects (random_objects.hpp): the convex hull against what a hull
// must be, the builder's pieces, sizes and determinism, and the mixed object source.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "core/error.hpp"
#include "expect_error.hpp"
#include "scene/procedural.hpp"
#include "scene/random_objects.hpp"
#include "scene/scene.hpp"

namespace sgg::detail {
namespace {

using sgg::test::expect_error;

// Every vertex of `hull` lies on or behind the plane of every face (convex, outward), and
// so does every point of `points`.
void expect_convex_and_containing(const Mesh& hull, const std::vector<Vec3d>& points, double tol) {
    for (size_t f = 0; f < hull.triangles.size(); ++f) {
        const auto& t = hull.triangles[f];
        const Vec3d a = hull.vertices[size_t(t[0])].cast<double>(), b = hull.vertices[size_t(t[1])].cast<double>(),
                    c = hull.vertices[size_t(t[2])].cast<double>();
        const Vec3d n = (b - a).cross(c - a).normalized();
        for (const Vec3d& p : points) ASSERT_LE(n.dot(p - a), tol) << "point outside face " << f;
        for (const Vec3f& v : hull.vertices) ASSERT_LE(n.dot(v.cast<double>() - a), tol) << "not convex at face " << f;
    }
}

TEST(ConvexHull, CubeCornersWithInteriorPointsGiveTheCube) {
    std::vector<Vec3d> points;
    Rng rng(3);
    for (int i = 0; i < 30; ++i) {  // interior points first, so the hull must drop them
        const double x = rng.uniform(-0.45, 0.45);
        const double y = rng.uniform(-0.45, 0.45);
        const double z = rng.uniform(-0.45, 0.45);
        points.push_back({x, y, z});
    }
    for (int corner = 0; corner < 8; ++corner)
        points.push_back({corner & 1 ? 0.5 : -0.5, corner & 2 ? 0.5 : -0.5, corner & 4 ? 0.5 : -0.5});
    const Mesh hull = convex_hull(points);
    EXPECT_EQ(hull.vertices.size(), 8u);
    EXPECT_EQ(hull.triangles.size(), 12u);  // a closed triangulated polyhedron with 8 vertices
    EXPECT_TRUE(check_mesh(hull).closed);
    EXPECT_NEAR(hull.signed_volume(), 1.0, 1e-12);
    expect_convex_and_containing(hull, points, 1e-12);
}

TEST(ConvexHull, RandomPointsGiveAClosedConvexHullOverThem) {
    for (uint64_t seed = 0; seed < 50; ++seed) {
        Rng rng(seed);
        std::vector<Vec3d> points;
        const int count = int(rng.uniform_int(4, 60));
        for (int i = 0; i < count; ++i) {
            const double x = rng.normal();
            const double y = rng.normal() * 0.3;
            const double z = rng.normal() * 2.0;
            points.push_back(Vec3d(x, y, z).cast<float>().cast<double>());  // exact as mesh vertices
        }
        const Mesh hull = convex_hull(points);
        const MeshCheck check = check_mesh(hull);
        EXPECT_TRUE(check.closed) << "seed " << seed;
        EXPECT_EQ(check.degenerate_triangles, 0u) << "seed " << seed;
        EXPECT_GT(hull.signed_volume(), 0.0);
        // Euler: a closed triangulated sphere has F = 2V - 4.
        EXPECT_EQ(hull.triangles.size(), 2 * hull.vertices.size() - 4) << "seed " << seed;
        Eigen::AlignedBox3d box;
        for (const Vec3d& q : points) box.extend(q);
        // Exact to float resolution (the mesh's vertices are floats): a point nearly in a
        // face's plane may be left a hair outside it.
        expect_convex_and_containing(hull, points, 1e-7 * box.diagonal().norm());
        for (const Vec3f& v : hull.vertices)  // only input points become vertices
            EXPECT_TRUE(std::any_of(points.begin(), points.end(),
                                    [&](const Vec3d& p) { return (p.cast<float>() - v).norm() == 0.0f; }));
    }
}

TEST(ConvexHull, FlatOrTooFewPointsAreRefused) {
    EXPECT_THROW(convex_hull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}), Error);
    std::vector<Vec3d> flat;
    for (int i = 0; i < 10; ++i) flat.push_back({double(i % 3), double(i / 3), 0.0});
    expect_error(kInternal, "no volume", [&] { convex_hull(flat); });
}

TEST(RandomObjects, PiecesKindsAndSizesFollowTheirRanges) {
    const FamilyInfo& info = family_info(kRandomFamily);
    EXPECT_STREQ(info.name, "random_convex");
    EXPECT_EQ(info.category, ShapeCategory::kRandom);
    std::map<int, int> pieces_seen;
    int faceted = 0, rounded = 0, boxes = 0;
    for (uint64_t seed = 0; seed < 200; ++seed) {
        Rng rng(seed);
        const ProceduralObject object = make_procedural_object(kRandomFamily, rng);
        const auto& p = object.params;
        EXPECT_NEAR(object.mesh.bounds().sizes().maxCoeff(), p[0], 1e-6) << "seed " << seed;
        EXPECT_GE(p[0], 0.03f);
        EXPECT_LE(p[0], 0.20f);
        EXPECT_EQ(p[2] + p[3] + p[4], p[1]) << "seed " << seed;
        ++pieces_seen[int(p[1])];
        faceted += int(p[2]);
        rounded += int(p[3]);
        boxes += int(p[4]);
    }
    EXPECT_EQ(pieces_seen.size(), 5u);  // 2 to 6 pieces
    EXPECT_EQ(pieces_seen.begin()->first, 2);
    EXPECT_EQ(pieces_seen.rbegin()->first, 6);
    EXPECT_GT(faceted, 150);
    EXPECT_GT(rounded, 150);
    EXPECT_GT(boxes, 150);
}

// Each piece overlaps one placed before it, so no piece floats apart: the pieces' bounding
// boxes, linked where they intersect, form one group (a necessary condition of overlap).
TEST(RandomObjects, TheUnionIsConnectedAndAsLargeAsItsPieces) {
    for (uint64_t seed = 0; seed < 100; ++seed) {
        Rng rng(seed);
        std::array<float, 8> params{};
        const Mesh mesh = build_random_convex(rng, 32, params);
        // The pieces are appended in order; each is closed, so the mesh splits into
        // vertex-connected components, one per piece.
        std::vector<int> parent(mesh.vertices.size());
        for (size_t i = 0; i < parent.size(); ++i) parent[i] = int(i);
        std::function<int(int)> root = [&](int v) { return parent[size_t(v)] == v ? v : parent[size_t(v)] = root(parent[size_t(v)]); };
        for (const auto& t : mesh.triangles)
            for (int k = 1; k < 3; ++k) parent[size_t(root(t[k]))] = root(t[0]);
        std::map<int, Eigen::AlignedBox3f> pieces;
        for (size_t v = 0; v < mesh.vertices.size(); ++v) pieces[root(int(v))].extend(mesh.vertices[v]);
        ASSERT_EQ(int(pieces.size()), int(params[1])) << "seed " << seed;
        std::vector<Eigen::AlignedBox3f> boxes;
        for (const auto& [r, box] : pieces) boxes.push_back(box);
        std::vector<bool> reached(boxes.size(), false);
        reached[0] = true;
        for (bool grew = true; grew;) {
            grew = false;
            for (size_t i = 0; i < boxes.size(); ++i)
                for (size_t j = 0; j < boxes.size(); ++j)
                    if (reached[i] && !reached[j] && boxes[i].intersects(boxes[j])) reached[j] = grew = true;
        }
        EXPECT_TRUE(std::all_of(reached.begin(), reached.end(), [](bool b) { return b; })) << "seed " << seed;
    }
}

Scene mixed_scene(double families, double random, double meshes, uint64_t seed,
                  const std::shared_ptr<const Mesh>& mesh) {
    ObjectSource source;
    source.kind = ObjectSource::Kind::kMixed;
    source.families = {9, 23};  // ball, cube
    source.weight_families = families;
    source.weight_random = random;
    source.weight_meshes = meshes;
    if (mesh) source.meshes = {mesh};
    SceneParams params;
    params.min_objects = 1;
    params.max_objects = 3;
    return build_scene(params, source, seed);
}

TEST(MixedSource, ObjectsComeFromEachSourceInProportionToItsWeight) {
    const auto mesh = std::make_shared<const Mesh>(make_box(0.05, 0.04, 0.03));
    std::map<std::string, int> counts;
    int total = 0;
    for (uint64_t seed = 0; seed < 600; ++seed) {
        const Scene scene = mixed_scene(1.0, 2.0, 1.0, seed, mesh);
        for (const SceneObject& obj : scene.objects) {
            ++total;
            if (obj.from_mesh) {
                EXPECT_EQ(obj.family_id, 0);
                EXPECT_EQ(obj.mesh, mesh);
                ++counts["mesh"];
            } else if (obj.family_id == kRandomFamily) {
                ++counts["random"];
            } else {
                EXPECT_TRUE(obj.family_id == 9 || obj.family_id == 23) << obj.family_id;
                ++counts["family"];
            }
        }
    }
    // Binomial standard deviations are about 1.5 % of `total` here; 5 % is far outside.
    EXPECT_NEAR(counts["family"] / double(total), 0.25, 0.05);
    EXPECT_NEAR(counts["random"] / double(total), 0.50, 0.05);
    EXPECT_NEAR(counts["mesh"] / double(total), 0.25, 0.05);
}

TEST(MixedSource, AZeroWeightSourceIsNeverDrawnAndTheSeedFixesTheScene) {
    for (uint64_t seed = 0; seed < 200; ++seed) {
        const Scene scene = mixed_scene(0.0, 1.0, 0.0, seed, nullptr);
        for (const SceneObject& obj : scene.objects) EXPECT_EQ(obj.family_id, kRandomFamily);
    }
    const Scene a = mixed_scene(1.0, 1.0, 0.0, 42, nullptr), b = mixed_scene(1.0, 1.0, 0.0, 42, nullptr);
    ASSERT_EQ(a.objects.size(), b.objects.size());
    for (size_t i = 0; i < a.objects.size(); ++i) {
        EXPECT_EQ(a.objects[i].family_id, b.objects[i].family_id);
        EXPECT_EQ(a.objects[i].mesh->vertices, b.objects[i].mesh->vertices);
        EXPECT_TRUE(a.objects[i].pose_world.isApprox(b.objects[i].pose_world, 0.0));
    }
}

}  // namespace
}  // namespace sgg::detail
