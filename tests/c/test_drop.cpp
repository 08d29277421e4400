// The drop: objects end on what supports them, not above it, and a drop
// that did not come to rest says so. Covers the inside test the separation pass relies on
// (touching, coincident, overlapping and concave parts, the bin's corners), the support-gap
// measure, and whole drops of procedural families and multi-part meshes on the plane and
// in the bin.
#include <gtest/gtest.h>
#include <ode/ode.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "config.hpp"
#include "core/error.hpp"
#include "drop_meshes.hpp"
#include "expect_error.hpp"
#include "core/ray_scene.hpp"
#include "scene/mesh_io.hpp"
#include "scene/physics.hpp"
#include "scene/procedural.hpp"
#include "core/rng.hpp"
#include "scene/scene.hpp"
#include "scene/trimesh_plane.hpp"

using namespace sgg::detail;
using sgg::drop_meshes::all_families;
using sgg::drop_meshes::box_from;
using sgg::drop_meshes::drop_config;
using sgg::test::expect_error;

namespace {

struct Box {
    Vec3d lo, size;
    bool contains(const Vec3d& p) const {
        return (p.array() > lo.array()).all() && (p.array() < (lo + size).array()).all();
    }
    double distance_to_surface(const Vec3d& p) const {
        const Vec3d d = ((lo - p).array().max((p - lo - size).array())).matrix();
        if (d.maxCoeff() <= 0) return -d.maxCoeff();  // inside: distance to the nearest face
        return d.cwiseMax(0.0).norm();
    }
};

// Points on a grid over the boxes' bounds (grid not aligned with their faces), checked
// against the analytic union; points within 1e-5 m of a face are skipped.
void expect_inside_matches(const std::vector<Box>& boxes, const char* what, int* mismatches_out = nullptr) {
    EmbreeDevice device(1);
    EmbreeScene scene(device, true);
    Eigen::AlignedBox3d bounds;
    for (const Box& b : boxes) {
        scene.add_mesh(box_from(b.lo, b.size), 1);
        bounds.extend(b.lo);
        bounds.extend(b.lo + b.size);
    }
    scene.commit();
    const Vec3d lo = bounds.min() - Vec3d::Constant(0.005), size = bounds.sizes() + Vec3d::Constant(0.01);
    int checked = 0, mismatches = 0;
    constexpr int n = 23;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            for (int k = 0; k < n; ++k) {
                const Vec3d p = lo + Vec3d((i + 0.37) / n * size.x(), (j + 0.61) / n * size.y(), (k + 0.29) / n * size.z());
                bool inside = false;
                double near = 1e9;
                for (const Box& b : boxes) {
                    inside |= b.contains(p);
                    near = std::min(near, b.distance_to_surface(p));
                }
                if (near < 1e-5) continue;
                ++checked;
                if (scene.contains(p.cast<float>()) != inside) {
                    if (++mismatches <= 5)
                        ADD_FAILURE() << what << ": point (" << p.transpose() << ") is " << (inside ? "inside" : "outside")
                                      << " but contains() says otherwise";
                }
            }
    EXPECT_GT(checked, n * n * n / 2) << what;
    EXPECT_EQ(mismatches, 0) << what << ": " << mismatches << " of " << checked << " points misclassified";
    if (mismatches_out) *mismatches_out = mismatches;
}

// Drops `seeds` scenes; every object of a settled scene must be within kMaxSupportGap of
// what supports it (a scene with a hovering object must say settled = 0), and at most
// `max_unsettled` scenes may be unsettled.
void expect_supported(const char* what, const sgg_config& c, const ObjectSource& source, int seeds, int max_unsettled) {
    EmbreeDevice device(1);
    int unsettled = 0, objects = 0;
    for (int seed = 0; seed < seeds; ++seed) {
        Scene scene = build_scene(scene_params_of(c), source, uint64_t(seed));
        simulate_drop(scene, physics_params_of(c), device);
        const std::vector<double> gaps = support_gaps(scene, device);
        unsettled += !scene.settled;
        objects += int(gaps.size());
        if (!scene.settled) continue;
        for (size_t i = 0; i < gaps.size(); ++i) {
            const Vec3d p = scene.objects[i].pose_world.translation();
            EXPECT_LE(gaps[i], kMaxSupportGap) << what << " seed " << seed << " object " << i << " (family "
                                               << scene.objects[i].family_id << ") at (" << p.transpose()
                                               << ") hovers " << 1e3 * gaps[i] << " mm above its support with settled = 1";
        }
        EXPECT_LE(support_penetration(scene), 1e-3) << what << " seed " << seed;
    }
    EXPECT_LE(unsettled, max_unsettled) << what << ": " << unsettled << " of " << seeds << " drops did not settle";
    EXPECT_GE(objects, seeds) << what;
}

}  // namespace

TEST(InsideTest, TouchingCubesShareAFace) {
    expect_inside_matches({{{-0.04, -0.02, -0.02}, {0.04, 0.04, 0.04}}, {{0.0, -0.02, -0.02}, {0.04, 0.04, 0.04}}},
                          "touching cubes");
}

TEST(InsideTest, PartialCoincidentFaceWithTJunctions) {
    expect_inside_matches({{{-0.04, -0.02, -0.02}, {0.04, 0.04, 0.04}}, {{0.0, -0.011, -0.007}, {0.025, 0.025, 0.025}}},
                          "offset cubes");
}

TEST(InsideTest, OverlappingPartsAndCoplanarFaces) {
    expect_inside_matches({{{-0.04, -0.02, -0.01}, {0.06, 0.04, 0.02}}, {{-0.02, -0.02, -0.01}, {0.06, 0.04, 0.02}}},
                          "coplanar overlap");
    expect_inside_matches({{{-0.02, -0.02, -0.02}, {0.04, 0.04, 0.04}}, {{-0.01, -0.01, -0.01}, {0.04, 0.04, 0.04}},
                           {{-0.03, -0.005, -0.005}, {0.07, 0.01, 0.01}}},
                          "three overlapping boxes");
}

TEST(InsideTest, ConcaveUnionOfParts) {
    expect_inside_matches({{{-0.04, -0.015, -0.005}, {0.08, 0.03, 0.01}}, {{-0.04, -0.015, 0.005}, {0.01, 0.03, 0.045}},
                           {{0.03, -0.015, 0.005}, {0.01, 0.03, 0.045}}},
                          "U of three boxes");
}

// The bin's floor and walls touch and overlap; the old parity test called the air in the
// bin's +x+y corner "inside", and the separation lifted objects there in 0.5 mm steps.
TEST(InsideTest, BinCornersAreAirInsideTheBin) {
    Bin bin;
    bin.present = true;
    bin.inner_x = 0.3;
    bin.inner_y = 0.2;
    bin.inner_z = 0.15;
    bin.wall = 0.01;
    std::vector<Box> boxes;
    for (const Bin::Box& b : bin.boxes()) boxes.push_back({b.centre - b.half, 2 * b.half});
    expect_inside_matches(boxes, "bin");
    // The air next to each inner corner, at several heights.
    EmbreeDevice device(1);
    EmbreeScene scene(device, true);
    for (const Mesh& part : bin.parts()) scene.add_mesh(part, kBinInstance);
    scene.commit();
    for (int sx = -1; sx <= 1; sx += 2)
        for (int sy = -1; sy <= 1; sy += 2)
            for (double z : {0.012, 0.03, 0.08, 0.155})
                for (double inset : {0.0005, 0.003, 0.02}) {
                    const Vec3f p(float(sx * (0.15 - inset)), float(sy * (0.1 - inset)), float(z));
                    EXPECT_FALSE(scene.contains(p)) << "air at (" << p.transpose() << ") is called inside the bin";
                }
}

TEST(SupportGap, MeasuresTheHeightAboveThePlaneAndOtherObjects) {
    EmbreeDevice device(1);
    Scene scene;
    SceneObject cube;
    cube.mesh = std::make_shared<const Mesh>(make_box(0.04, 0.04, 0.04));
    SceneObject ball;
    ball.mesh = std::make_shared<const Mesh>(make_sphere(0.03, 32));
    // A cube 5 mm above the plane, a ball 2 mm above the cube's top: its lowest point is a
    // pole vertex, below a corner-free face of the cube (found by the up rays).
    cube.pose_world.translation() = Vec3d(0, 0, 0.025);
    ball.pose_world.translation() = Vec3d(0.003, -0.002, 0.025 + 0.02 + 0.002 + 0.03);
    scene.objects = {cube, ball};
    std::vector<double> gaps = support_gaps(scene, device);
    EXPECT_NEAR(gaps[0], 0.005, 1e-4);
    EXPECT_NEAR(gaps[1], 0.002, 2e-4);
    // With `enough`, the rays stop at a distance within it: the same verdict on each side of
    // the bound, and an object beyond it still gets its exact gap.
    for (double enough : {0.001, 0.003, 0.006}) {
        const std::vector<double> quick = support_gaps(scene, device, 0.002, nullptr, enough);
        for (size_t i = 0; i < gaps.size(); ++i) {
            EXPECT_EQ(quick[i] <= enough, gaps[i] <= enough) << "object " << i << " enough " << enough;
            EXPECT_GE(quick[i], gaps[i]) << "object " << i << " enough " << enough;
            if (gaps[i] > enough) {
                EXPECT_EQ(quick[i], gaps[i]) << "object " << i << " enough " << enough;
            }
        }
    }
    // Resting: both 0.
    scene.objects[0].pose_world.translation().z() = 0.02;
    scene.objects[1].pose_world.translation().z() = 0.04 + 0.03;
    gaps = support_gaps(scene, device);
    EXPECT_LT(gaps[0], 1e-5);
    EXPECT_LT(gaps[1], 1e-4);
    // A cube tilted onto an edge, its edge 3 mm above a bin floor: the bin's floor top is at
    // z = wall.
    scene.objects = {cube};
    scene.bin.present = true;
    scene.bin.inner_x = scene.bin.inner_y = 0.3;
    scene.bin.inner_z = 0.1;
    scene.bin.wall = 0.01;
    scene.objects[0].pose_world = Iso3d(Eigen::AngleAxisd(M_PI / 4, Vec3d::UnitX()));
    scene.objects[0].pose_world.translation() = Vec3d(0.1, 0.1, 0.01 + 0.003 + 0.02 * std::sqrt(2.0));
    EXPECT_NEAR(support_gaps(scene, device)[0], 0.003, 1e-4);
    // With `only`, an unflagged object is skipped.
    const std::vector<bool> none(1, false);
    EXPECT_EQ(support_gaps(scene, device, 0.002, &none)[0], 0.0);
}

// The drop asks support_gaps only whether each object is within kMaxSupportGap (`enough`),
// which settles objects near the floor without rays. On dropped scenes, plane and bin, with
// each object in turn also raised by amounts on both sides of the bound (over the floor, on
// other objects, against walls), that verdict must be the full measure's.
TEST(SupportGap, TheQuickVerdictIsTheFullMeasuresOnDroppedScenes) {
    EmbreeDevice device(1);
    int near_floor = 0, beyond = 0;
    for (const bool bin : {false, true}) {
        const sgg_config c = drop_config(3, 4, bin);
        for (int seed = 0; seed < 3; ++seed) {
            Scene scene = build_scene(scene_params_of(c), all_families(), uint64_t(seed));
            simulate_drop(scene, physics_params_of(c), device);
            for (size_t i = 0; i < scene.objects.size(); ++i)
                for (const double raise : {0.0, 0.00099, 0.00101, 0.003}) {
                    Scene raised = scene;
                    raised.objects[i].pose_world.translation().z() += raise;
                    const double full = support_gaps(raised, device)[i];
                    const double quick = support_gaps(raised, device, 0.002, nullptr, kMaxSupportGap)[i];
                    EXPECT_EQ(quick <= kMaxSupportGap, full <= kMaxSupportGap)
                        << (bin ? "bin" : "plane") << " seed " << seed << " object " << i << " raised " << raise
                        << ": quick " << quick << ", full " << full;
                    EXPECT_GE(quick, full);
                    near_floor += full <= kMaxSupportGap;
                    beyond += full > kMaxSupportGap;
                }
        }
    }
    EXPECT_GT(near_floor, 15);
    EXPECT_GT(beyond, 15);
}

TEST(Drop, ABallInTheBinRestsOnTheFloorWhereverItLands) {
    expect_supported("ball in bin", drop_config(1, 1, true), [] {
        ObjectSource s;
        s.families = {9};
        return s;
    }(), 40, 0);
}

TEST(Drop, ProceduralFamiliesRestOnTheirSupport) {
    expect_supported("plane", drop_config(1, 5, false), all_families(), 25, 1);
    expect_supported("bin", drop_config(1, 5, true), all_families(), 25, 2);
}

TEST(Drop, RandomObjectsRestOnTheirSupport) {
    ObjectSource random;
    random.families = {kRandomFamily};
    expect_supported("random on plane", drop_config(1, 4, false), random, 25, 1);
    expect_supported("random in bin", drop_config(1, 4, true), random, 25, 2);
}

TEST(Drop, MultiPartMeshesRestOnTheirSupport) {
    const ObjectSource parts =
        sgg::drop_meshes::multipart_source(std::filesystem::temp_directory_path() / "sgmgrasp_test_drop_meshes");
    ASSERT_EQ(parts.meshes.size(), sgg::drop_meshes::multipart_meshes().size());
    expect_supported("parts on plane", drop_config(1, 4, false), parts, 25, 1);
    expect_supported("parts in bin", drop_config(1, 4, true), parts, 25, 2);
}

// The drop's own trimesh-plane contacts against ODE's collider (dCollide) on the same
// geoms: procedural meshes of every family at random poses across the plane, both pair
// orders, a horizontal and a tilted plane, with and without the contact cap biting. Every
// field the contact joint reads, and the geoms and sides, must be identical.
TEST(TrimeshPlane, ContactsAreODEsBitForBit) {
    dInitODE2(0);
    dAllocateODEDataForThread(dAllocateMaskAll);
    dSpaceID space = dSimpleSpaceCreate(nullptr);
    const Vec3d tilted = Vec3d(0.3, -0.2, 1.0).normalized();
    const dGeomID planes[] = {dCreatePlane(space, 0, 0, 1, 0), dCreatePlane(space, tilted.x(), tilted.y(), tilted.z(), 0.01)};
    Rng rng(7);
    PlaneContactScratch scratch;
    int compared = 0, capped = 0, none = 0;
    for (int32_t family = 0; family < kShapeFamilyCount; ++family) {
        const Mesh mesh = make_procedural_object(family, rng).mesh;
        const CollisionMesh collision(mesh);
        dTriMeshDataID data = dGeomTriMeshDataCreate();
        collision.build(data);
        dGeomID trimesh = dCreateTriMesh(space, data, nullptr, nullptr, nullptr);
        const double radius = mesh.bounds().sizes().norm() / 2;
        for (int pose = 0; pose < 6; ++pose) {
            const Eigen::Quaterniond q = uniform_rotation(rng);
            const dQuaternion dq = {q.w(), q.x(), q.y(), q.z()};
            dGeomSetQuaternion(trimesh, dq);
            // From clear of the plane (pose 0) to sunk a little past the centre.
            dGeomSetPosition(trimesh, rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3),
                             pose == 0 ? 2 * radius : radius * rng.uniform(-0.2, 0.9));
            for (const dGeomID plane : planes)
                for (const int max_contacts : {48, 5})
                    for (const bool mesh_first : {true, false}) {
                        dContact expected[48], got[48];
                        const int n = mesh_first ? dCollide(trimesh, plane, max_contacts, &expected[0].geom, sizeof(dContact))
                                                 : dCollide(plane, trimesh, max_contacts, &expected[0].geom, sizeof(dContact));
                        const int m = trimesh_plane_contacts(collision, trimesh, plane, mesh_first, max_contacts, got, scratch);
                        ASSERT_EQ(m, n) << "family " << family << " pose " << pose;
                        for (int i = 0; i < n; ++i) {
                            const dContactGeom &e = expected[i].geom, &g = got[i].geom;
                            for (int k = 0; k < 3; ++k) {
                                EXPECT_EQ(g.pos[k], e.pos[k]) << "family " << family << " contact " << i;
                                EXPECT_EQ(g.normal[k], e.normal[k]) << "family " << family << " contact " << i;
                            }
                            EXPECT_EQ(g.depth, e.depth) << "family " << family << " contact " << i;
                            EXPECT_EQ(g.g1, e.g1);
                            EXPECT_EQ(g.g2, e.g2);
                            EXPECT_EQ(g.side1, e.side1);
                            EXPECT_EQ(g.side2, e.side2);
                        }
                        ++compared;
                        capped += n == max_contacts;
                        none += n == 0;
                    }
        }
        dGeomDestroy(trimesh);
        dGeomTriMeshDataDestroy(data);
    }
    dSpaceDestroy(space);
    // The poses must cover all three cases: no contact, some, and the cap reached.
    EXPECT_GT(none, 0);
    EXPECT_GT(capped, compared / 10);
    EXPECT_LT(none + capped, compared);
}

// Plane seed 52 (3 objects): one object leans on another and, under ODE's soft contacts,
// jitters at a few tenths of a rad/s while creeping a few millimetres. Its instantaneous
// velocities never stay below the rest thresholds for 12 steps, so on that test alone the
// drop ran to the 6 s time limit and reported settled = 0. From about 1 s on it stays, for a
// whole 0.25 s window, within what the thresholds allow over the window of where it was at
// the window's start. It must settle long before the limit, on its support.
TEST(Drop, AJitteringLeanAtRestOnAverageEndsTheDrop) {
    EmbreeDevice device(1);
    const sgg_config c = drop_config(3, 3, false);
    Scene scene = build_scene(scene_params_of(c), all_families(), 52);
    simulate_drop(scene, physics_params_of(c), device);
    EXPECT_TRUE(scene.settled);
    EXPECT_LE(scene.settle_time_s, 1.5);
    const std::vector<double> gaps = support_gaps(scene, device);
    for (size_t i = 0; i < gaps.size(); ++i) EXPECT_LE(gaps[i], kMaxSupportGap) << "object " << i;
    EXPECT_LE(support_penetration(scene), 1e-3);
}

// A drop cut short by the time limit is not at rest, and says so.
TEST(Drop, ADropStoppedByTheTimeLimitIsNotSettled) {
    EmbreeDevice device(1);
    sgg_config c = drop_config(3, 3, true);
    c.physics_time_limit_s = 0.05;
    Scene scene = build_scene(scene_params_of(c), all_families(), 5);
    simulate_drop(scene, physics_params_of(c), device);
    EXPECT_FALSE(scene.settled);
}

// What made ODE call its fatal handlers (dError, dDebug: a 1e25 m cube aborted the process, a
// 500 m box failed inside ODE, found by tests/c/test_hardening.cpp's meshes), and poses and
// meshes of the same kind, are refused before ODE sees them: Error(kPhysics) naming the
// object and why, never ODE's message.
TEST(Drop, WhatWouldMakeOdeFailIsRefusedBeforeTheDropNamingTheObject) {
    EmbreeDevice device(1);
    const sgg_config c = drop_config(2, 2, false);
    const Scene good = build_scene(scene_params_of(c), all_families(), 7);
    ASSERT_EQ(good.objects.size(), 2u);
    const auto with_mesh = [&](Mesh mesh) {
        Scene s = good;
        s.objects[1].mesh = std::make_shared<const Mesh>(std::move(mesh));
        return s;
    };
    const auto with_pose = [&](auto edit) {
        Scene s = good;
        edit(s.objects[1].pose_world);
        return s;
    };
    Mesh point;  // a triangle with its three vertices at one point
    point.vertices = {Vec3f(0.01f, 0.02f, 0.03f), Vec3f(0.01f, 0.02f, 0.03f), Vec3f(0.01f, 0.02f, 0.03f)};
    point.triangles = {Eigen::Vector3i(0, 1, 2)};
    Mesh nan_vertex = make_box(0.05, 0.05, 0.05);
    nan_vertex.vertices[3].x() = NAN;
    Mesh bad_index = make_box(0.05, 0.05, 0.05);
    bad_index.triangles[2][1] = int(bad_index.vertices.size());
    const struct {
        const char* name;
        Scene scene;
        const char* reason;
    } cases[] = {
        {"1e25 m cube", with_mesh(make_box(1e25, 1e25, 1e25)), "m across"},
        {"500 m box", with_mesh(make_box(500, 500, 500)), "m across"},
        {"mesh without triangles", with_mesh(Mesh{}), "no triangle"},
        {"all vertices at one point", with_mesh(point), "m across"},
        {"NaN vertex", with_mesh(nan_vertex), "not finite"},
        {"index past the vertices", with_mesh(bad_index), "indexes vertex"},
        {"NaN position", with_pose([](Iso3d& p) { p.translation().x() = NAN; }), "not finite"},
        {"1e9 m away", with_pose([](Iso3d& p) { p.translation().z() = 1e9; }), "from the world origin"},
        {"scaled by 1000", with_pose([](Iso3d& p) { p.linear() *= 1000.0; }), "not a rotation"},
        {"mirrored", with_pose([](Iso3d& p) { p.linear().col(0) *= -1.0; }), "not a rotation"},
    };
    for (const auto& k : cases) {
        Scene scene = k.scene;
        const std::string what =
            expect_error(kPhysics, "object 2", [&] { simulate_drop(scene, physics_params_of(c), device); });
        EXPECT_NE(what.find(k.reason), std::string::npos) << k.name << ": " << what;
        EXPECT_EQ(what.find("inside ODE"), std::string::npos) << k.name << ": " << what;
    }
    Scene fine = good;
    EXPECT_NO_THROW(simulate_drop(fine, physics_params_of(c), device)) << "the checks refuse a normal scene";
}

// Should ODE reach its fatal handlers all the same (a bug), the process stops with ODE's
// message: nothing is thrown through ODE's C frames.
TEST(DropDeathTest, OdesFatalErrorsAbortWithTheirMessage) {
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    EmbreeDevice device(1);
    Scene empty;
    simulate_drop(empty, PhysicsParams{}, device);  // installs the handlers
    EXPECT_DEATH(dError(7, "a test of %s", "dError"), "fatal: the drop simulation failed inside ODE \\(ODE 7: a test of dError\\)");
    EXPECT_DEATH(dDebug(8, "a test of %s", "dDebug"), "ODE 8: a test of dDebug");
}
