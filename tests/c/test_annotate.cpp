// Grasp annotation on small hand-built scenes seen by a camera looking straight
// down: objects at z ~ 0.5 m on a support plane at z = 0.55 m, instance mask ray cast
// from the Embree scene. Expected grasps follow from the shapes analytically.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <set>
#include <algorithm>

#include "annotate/annotate.hpp"
#include "annotate/annotate_fingers.hpp"
#include "core/error.hpp"
#include "expect_error.hpp"
#include "scene/procedural.hpp"
#include "core/rng.hpp"
#include "test_scenes.hpp"

using namespace sgg::detail;
using sgg::test::expect_error;
using namespace sgg::test_scenes;

namespace {

Vec3f contact_a(const Grasp& g) { return {g.contact_a[0], g.contact_a[1], g.contact_a[2]}; }
Vec3f contact_b(const Grasp& g) { return {g.contact_b[0], g.contact_b[1], g.contact_b[2]}; }

// Index of the face of `mesh` that contains `p` (within tol metres) with the smallest
// distance to its plane (a point near an edge is close to both faces), or -1.
int face_containing(const Mesh& mesh, const Vec3f& p, float tol = 2e-5f) {
    int best = -1;
    float best_distance = tol;
    for (size_t f = 0; f < mesh.triangles.size(); ++f) {
        const auto& t = mesh.triangles[f];
        const Vec3f a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
        const Vec3f n = (b - a).cross(c - a);
        const float area2 = n.norm();
        if (!(area2 > 0)) continue;
        const float distance = std::abs(n.dot(p - a)) / area2;
        if (distance > best_distance) continue;
        // Signed distances to the three edge lines, inside positive.
        const bool inside = n.dot((b - a).cross(p - a)) / area2 >= -tol * (b - a).norm() &&
                            n.dot((c - b).cross(p - b)) / area2 >= -tol * (c - b).norm() &&
                            n.dot((a - c).cross(p - c)) / area2 >= -tol * (a - c).norm();
        if (inside) {
            best = int(f);
            best_distance = distance;
        }
    }
    return best;
}

double wrapped_angle_difference(double x, double y) {
    double d = std::fmod(std::abs(x - y), kPi);
    return std::min(d, kPi - d);
}

// The mask instances under the rectangle's two jaws, 21 samples along each jaw.
std::vector<uint8_t> jaw_instances(const Grasp& g, const std::vector<uint8_t>& mask, const Intrinsics& k) {
    const Eigen::Vector2d along(std::cos(g.angle), -std::sin(g.angle));
    const Eigen::Vector2d side(-along.y(), along.x());
    const Eigen::Vector2d c(g.center_x, g.center_y);
    std::vector<uint8_t> ids;
    for (double sign : {-1.0, 1.0})
        for (int i = 0; i <= 20; ++i) {
            const Eigen::Vector2d px = c + sign * 0.5 * g.opening * along + (i / 20.0 - 0.5) * g.jaw * side;
            ids.push_back(mask[size_t(std::lround(px.y()) * k.width + std::lround(px.x()))]);
        }
    return ids;
}

// Recomputes from the meshes what every grasp must satisfy: contacts on its own object,
// friction cones, contact-line tilt, phi-bar, and the rectangle geometry.
void expect_valid_grasps(const AnnotateInput& in, const std::vector<Grasp>& grasps,
                         const AnnotateParams& p) {
    const double cone = std::atan(double(p.friction));
    for (const Grasp& g : grasps) {
        const Mesh* mesh = nullptr;
        for (const auto& o : in.objects)
            if (o.instance_id == g.object) mesh = o.mesh;
        ASSERT_NE(mesh, nullptr) << "grasp of unknown object " << g.object;
        const Vec3f a = contact_a(g), b = contact_b(g);
        const int fa = face_containing(*mesh, a), fb = face_containing(*mesh, b);
        ASSERT_GE(fa, 0) << "contact a is not on object " << g.object;
        ASSERT_GE(fb, 0) << "contact b is not on object " << g.object;
        const Vec3d na = mesh->face_normal_area(fa).cast<double>().normalized();
        const Vec3d nb = mesh->face_normal_area(fb).cast<double>().normalized();
        const Vec3d d = (b - a).cast<double>().normalized();
        // Inward normal at a along d, inward normal at b against d.
        const double phi_a = std::acos(std::clamp(-na.dot(d), -1.0, 1.0));
        const double phi_b = std::acos(std::clamp(nb.dot(d), -1.0, 1.0));
        EXPECT_LE(phi_a, cone + 1e-4);
        EXPECT_LE(phi_b, cone + 1e-4);
        EXPECT_NEAR(g.antipodality, 0.5 * (phi_a + phi_b), 1e-4);
        EXPECT_LE(std::asin(std::abs(d.z())), p.line_tolerance_deg * kPi / 180 + 1e-4);
        EXPECT_LE((b - a).norm(), p.gripper_max_opening + 1e-6);

        const Eigen::Vector2d ua = in.intrinsics.project(a.cast<double>());
        const Eigen::Vector2d ub = in.intrinsics.project(b.cast<double>());
        const Eigen::Vector2d centre = in.intrinsics.project(0.5 * (a + b).cast<double>());
        EXPECT_NEAR(g.center_x, centre.x(), 1e-3);
        EXPECT_NEAR(g.center_y, centre.y(), 1e-3);
        // The rectangle spans the fingers' inner faces: each `clearance` outside its contact
        // (margin * d / 2, at least 1 mm, the gap d + 2 * clearance within the gripper).
        const double dist = (b - a).norm();
        const double clearance = finger_clearance((b - a).norm(), p);
        EXPECT_GE(clearance, kMinFingerClearance) << "no room for the fingers within the gripper";
        EXPECT_NEAR(g.opening, (ub - ua).norm() * (dist + 2 * clearance) / dist, 1e-3);
        EXPECT_LE(g.opening / (ub - ua).norm() * dist, p.gripper_max_opening * (1 + 1e-5))
            << "the rectangle is wider than the gripper opens";
        EXPECT_NEAR(g.jaw, p.jaw_fraction * g.opening, 1e-3);
        EXPECT_GE(g.angle, -kPi / 2);
        EXPECT_LT(g.angle, kPi / 2);
        EXPECT_LT(wrapped_angle_difference(g.angle, std::atan2(-(ub - ua).y(), (ub - ua).x())), 1e-4);
        const Eigen::Vector2d com = in.intrinsics.project(mesh->volume_centroid());
        EXPECT_NEAR(g.score, p.weight_distance * (centre - com).norm() + p.weight_antipodality * g.antipodality,
                    1e-3);
    }
}

// The annotator's defaults on 64 x 48 tiles, 10 px on the 640 x 480 test image (the default
// is 16 x 12): more rectangles per object, so more grasps to check.
AnnotateParams fine_tiles() {
    AnnotateParams p;
    p.tiles_x = 64;
    p.tiles_y = 48;
    return p;
}

// Local coordinates of a point in a mesh's pose.
Vec3f to_local(const Eigen::Affine3d& t, const Vec3f& p) {
    return (t.inverse() * p.cast<double>()).cast<float>();
}

}  // namespace

TEST(AnnotateHelpers, TestShapesAreClosedAndOutward) {
    for (const Mesh& m : {box_at({0.03f, 0.02f, 0.015f}, pose({0, 0, 0.5}, 0.3)),
                          cylinder_at(0.025f, 0.04f, 48, pose({0, 0, 0.5})),
                          sphere_at(0.03f, 48, {0, 0, 0.5})}) {
        EXPECT_TRUE(check_mesh(m).closed);
        EXPECT_GT(m.signed_volume(), 0);
    }
}

TEST(Annotate, GraspAngleFollowsGgcnnConvention) {
    EXPECT_NEAR(grasp_angle(1, 0), 0, 1e-6);
    EXPECT_NEAR(grasp_angle(-1, 0), 0, 1e-6);
    EXPECT_NEAR(grasp_angle(1, -1), kPi / 4, 1e-6);   // up-right in the image: anticlockwise
    EXPECT_NEAR(grasp_angle(1, 1), -kPi / 4, 1e-6);
    EXPECT_NEAR(grasp_angle(-1, -1), -kPi / 4, 1e-6);  // same line, opposite direction
    EXPECT_NEAR(grasp_angle(0, -1), -kPi / 2, 1e-6);   // vertical lines map to -pi/2, never +pi/2
    EXPECT_NEAR(grasp_angle(0, 1), -kPi / 2, 1e-6);
}

TEST(Annotate, FingerClearanceIsTheMarginWithinTheGrippersRoom) {
    AnnotateParams p;
    p.gripper_max_opening = 0.10f;
    p.opening_margin = 0.2f;
    EXPECT_FLOAT_EQ(finger_clearance(0.05f, p), 0.005f);   // 0.2 * 5 cm / 2
    EXPECT_FLOAT_EQ(finger_clearance(0.005f, p), 0.001f);  // 0.5 mm raised to the 1 mm floor
    EXPECT_NEAR(finger_clearance(0.094f, p), 0.003f, 1e-8);  // 9.4 mm wanted, 3 mm of room a side
    EXPECT_LT(finger_clearance(0.0995f, p), 0.0f);         // 0.25 mm of room: no grasp
    p.opening_margin = 0.0f;
    EXPECT_FLOAT_EQ(finger_clearance(0.05f, p), 0.001f);
}

TEST(Annotate, LyingBoxIsGraspedAcrossParallelSideFacesOnly) {
    const double yaw = 30 * kPi / 180;
    const Vec3f half(0.03f, 0.02f, 0.015f);
    const Eigen::Affine3d t = pose({0.02, -0.01, kSupportZ - half.z()}, yaw);
    TestScene s;
    s.add_object(box_at(half, t), 1);
    const AnnotateInput& in = s.build();
    AnnotateParams p;
    p.friction = 0.15f;  // nearly perpendicular grasps, so the contact distance is the face distance
    const auto grasps = annotate_grasps(in, p, 7);
    ASSERT_GE(grasps.size(), 3u);
    expect_valid_grasps(in, grasps, p);
    for (const Grasp& g : grasps) {
        const Vec3f a = to_local(t, contact_a(g)), b = to_local(t, contact_b(g));
        // The shape-derived maximum opening (1.2 x the 4 cm minor width) rules out the 6 cm faces.
        EXPECT_NEAR(std::abs(a.y()), half.y(), 1e-5);
        EXPECT_NEAR(a.y(), -b.y(), 1e-5);
        const double z_mid = 0.5 * (g.contact_a[2] + g.contact_b[2]);
        const double face_distance_px = 2 * half.y() * in.intrinsics.fx / z_mid;
        const Eigen::Vector2d ua = in.intrinsics.project(contact_a(g).cast<double>());
        const Eigen::Vector2d ub = in.intrinsics.project(contact_b(g).cast<double>());
        EXPECT_NEAR((ub - ua).norm(), face_distance_px, 2.0);
        // The opening axis is the box's local y axis, rotated by the yaw in the image.
        EXPECT_LT(wrapped_angle_difference(g.angle, grasp_angle(-std::sin(yaw), std::cos(yaw))),
                  std::atan(p.friction) + 0.01);
    }
}

TEST(Annotate, BoxContactDistanceFollowsFrictionAngle) {
    // At the default friction, oblique grasps between parallel faces are longer by 1/cos(phi).
    const Vec3f half(0.03f, 0.02f, 0.015f);
    TestScene s;
    s.add_object(box_at(half, pose({0, 0, kSupportZ - half.z()}, -0.4)), 1);
    const AnnotateInput& in = s.build();
    const AnnotateParams p = fine_tiles();
    const auto grasps = annotate_grasps(in, p, 3);
    ASSERT_GE(grasps.size(), 3u);
    expect_valid_grasps(in, grasps, p);
    for (const Grasp& g : grasps)
        EXPECT_NEAR((contact_b(g) - contact_a(g)).norm(), 2 * half.y() / std::cos(g.antipodality), 1e-4);
}

TEST(Annotate, CylindersAndSphereAreGraspedAcrossTheirDiameter) {
    struct Case {
        const char* name;
        Mesh mesh;
        float radius;
        Eigen::Affine3d pose;
    };
    const float r = 0.025f;
    const Eigen::Affine3d standing = pose({-0.03, 0.02, kSupportZ - 0.04});
    const Eigen::Affine3d lying = pose({0.01, 0.03, kSupportZ - r}, 0.7, kPi / 2);
    const Eigen::Affine3d ball = pose({0.0, -0.02, kSupportZ - 0.03});
    std::vector<Case> cases;
    cases.push_back({"standing cylinder", cylinder_at(r, 0.04f, 48, standing), r, standing});
    cases.push_back({"lying cylinder", cylinder_at(r, 0.06f, 48, lying), r, lying});
    cases.push_back({"sphere", sphere_at(0.03f, 48, ball.translation()), 0.03f, ball});
    AnnotateParams p = fine_tiles();  // diameter grasps all centre near the axis: small tiles keep several
    p.friction = 0.15f;
    for (auto& c : cases) {
        SCOPED_TRACE(c.name);
        TestScene s;
        s.add_object(c.mesh, 3);
        const AnnotateInput& in = s.build();
        const auto grasps = annotate_grasps(in, p, 11);
        ASSERT_GE(grasps.size(), 2u);
        expect_valid_grasps(in, grasps, p);
        for (const Grasp& g : grasps) {
            const Vec3f a = to_local(c.pose, contact_a(g)), b = to_local(c.pose, contact_b(g));
            // A chord of length L whose inward normals both make angle phi with it has a part c
            // across the axis with |c|^2 = 2 r L cos(phi) (every direction is across for the
            // sphere): L = 2 r cos(phi) across the axis, 2 r / cos(phi) when tilted along it.
            // Facets sag by 0.2% of r and tilt their normal by up to half a facet angle
            // (3.75 deg) from the radial direction at their edges, hence 1.5% of r.
            const bool sphere = std::string(c.name) == "sphere";
            const Vec3f across = sphere ? Vec3f(b - a) : Vec3f(b.x() - a.x(), b.y() - a.y(), 0.0f);
            EXPECT_NEAR(across.squaredNorm() / (2 * c.radius * std::cos(g.antipodality)), (b - a).norm(),
                        0.015 * c.radius);
            EXPECT_GT((b - a).norm(), 2 * c.radius * 0.98);
            if (!sphere) {
                // Never across the flat caps (local z): those pairs are 12 cm apart, over the
                // shape-derived maximum, or their normals face the camera.
                EXPECT_LT(std::abs(a.z()), 0.06f);
                EXPECT_LT(std::abs((b - a).normalized().z()), std::sin(std::atan(p.friction)) + 1e-3);
            }
        }
    }
}

TEST(Annotate, TessellationWidensTheNormalToleranceButCreasesDoNot) {
    // An 8-stack sphere has no face within 5 deg of vertical (the equator bands tilt 11.25 deg),
    // but the bend between the two bands says the true surface is vertical between them.
    AnnotateParams p;
    p.normal_tolerance_deg = 5;
    {
        TestScene s;
        s.add_object(sphere_at(0.03f, 16, {0.0, 0.0, kSupportZ - 0.03}), 1);
        const AnnotateInput& in = s.build();
        const auto grasps = annotate_grasps(in, p, 6);
        ASSERT_FALSE(grasps.empty());
        expect_valid_grasps(in, grasps, p);
    }
    {
        // A box tilted by 11.25 deg about x: its side faces meet the top at a 90 deg crease,
        // which is a real edge, so the y faces stay out; the x faces are vertical but 5 cm apart,
        // over the 1.2 x 3 cm (y-width) shape limit. Nothing is graspable.
        TestScene s;
        s.add_object(box_at({0.025f, 0.015f, 0.015f}, pose({0.0, 0.0, kSupportZ - 0.03}, 0, 11.25 * kPi / 180)), 1);
        EXPECT_TRUE(annotate_grasps(s.build(), p, 6).empty());
        p.normal_tolerance_deg = 12;  // control: with the tolerance the faces pass
        EXPECT_FALSE(annotate_grasps(s.build(), p, 6).empty());
    }
}

TEST(Annotate, ObjectWiderThanGripperGetsNoGrasp) {
    const Vec3f half(0.075f, 0.06f, 0.015f);
    TestScene s;
    s.add_object(box_at(half, pose({0, 0, kSupportZ - half.z()}, 0.2)), 1);
    const AnnotateInput& in = s.build();
    AnnotateParams p;
    EXPECT_TRUE(annotate_grasps(in, p, 5).empty());
    p.gripper_max_opening = 0.2f;  // a gripper that opens wide enough grasps it across 12 cm
    const auto wide = annotate_grasps(in, p, 5);
    ASSERT_FALSE(wide.empty());
    expect_valid_grasps(in, wide, p);
}

TEST(Annotate, BoxAgainstBinWallGetsNoGraspIntoTheWall) {
    // Wall at x in [0, 1 cm]: straight below the camera, so no wall pixel is seen in front of
    // the box and the mask and the 3D check agree. The 4 cm cube-like box touches it at x = 0.
    const Vec3f half(0.02f, 0.02f, 0.015f);
    const Eigen::Affine3d t = pose({-half.x(), 0.0, kSupportZ - half.z()});
    const Mesh wall = box_at({0.005f, 0.1f, 0.04f}, pose({0.005, 0.0, kSupportZ - 0.04}));
    AnnotateParams p;
    auto wall_side_contacts = [&](const std::vector<Grasp>& grasps) {
        int count = 0;
        for (const Grasp& g : grasps)
            for (const Vec3f& c : {contact_a(g), contact_b(g)}) count += to_local(t, c).x() > half.x() - 1e-5f;
        return count;
    };
    {
        TestScene free_box;
        free_box.add_object(box_at(half, t), 1);
        EXPECT_GT(wall_side_contacts(annotate_grasps(free_box.build(), p, 9)), 0)
            << "without the wall the box is grasped across x too";
    }
    TestScene s;
    s.add_object(box_at(half, t), 1);
    s.add_obstacle(wall, kBinInstance);
    const AnnotateInput& in = s.build();
    // The mask alone already keeps jaws off the wall's pixels; a copy with the wall erased
    // from the mask shows that the ray-cast finger check keeps the fingers out on its own.
    std::vector<uint8_t> mask_without_wall = s.mask();
    std::replace(mask_without_wall.begin(), mask_without_wall.end(), uint8_t(kBinInstance), uint8_t(0));
    AnnotateInput rays_only = in;
    rays_only.mask = mask_without_wall.data();
    std::vector<Grasp> grasps = annotate_grasps(in, p, 9);
    ASSERT_FALSE(grasps.empty());
    expect_valid_grasps(in, grasps, p);
    EXPECT_EQ(wall_side_contacts(grasps), 0);
    const std::vector<Grasp> rays_only_grasps = annotate_grasps(rays_only, p, 9);
    ASSERT_FALSE(rays_only_grasps.empty());
    EXPECT_EQ(wall_side_contacts(rays_only_grasps), 0);
    for (const Grasp& g : rays_only_grasps) {
        const Vec3f a = contact_a(g), b = contact_b(g);
        Vec3f axis(b.x() - a.x(), b.y() - a.y(), 0);
        axis.normalize();
        const Vec3f across(-axis.y(), axis.x(), 0);
        const float clearance = finger_clearance((b - a).norm(), p);
        for (const auto& [contact, out] : {std::pair{a, Vec3f(-axis)}, std::pair{b, axis}})
            for (float s1 : {clearance, clearance + p.finger_thickness})
                for (float s2 : {-0.5f * p.finger_width, 0.5f * p.finger_width})
                    EXPECT_LT((contact + s1 * out + s2 * across).x(), 0.0f);
    }
    for (const Grasp& g : grasps) {
        // The rectangle's jaws cover no wall pixel.
        for (const uint8_t id : jaw_instances(g, s.mask(), in.intrinsics)) EXPECT_NE(id, kBinInstance);
    }
}

TEST(Annotate, FingersMustNotHitTheObjectsOwnOverhang) {
    // A mushroom: a 3 cm stem under an 8 cm cap. Fingers lowered to the stem hit the cap,
    // which the mask cannot tell (the cap is the same object), so only the cap is grasped.
    const Vec3f stem_half(0.015f, 0.015f, 0.02f), cap_half(0.04f, 0.04f, 0.008f);
    const Vec3d stem_centre(0.0, 0.0, kSupportZ - stem_half.z());
    Mesh stem = box_at(stem_half, pose(stem_centre));
    Mesh mushroom = stem;
    mushroom.append(box_at(cap_half, pose(stem_centre - Vec3d(0, 0, stem_half.z() + cap_half.z()))));
    const float cap_bottom = kSupportZ - 2 * stem_half.z();
    AnnotateParams p;
    {
        TestScene bare;
        bare.add_object(stem, 1);
        EXPECT_FALSE(annotate_grasps(bare.build(), p, 2).empty()) << "the bare stem is graspable";
    }
    TestScene s;
    s.add_object(mushroom, 1);
    const AnnotateInput& in = s.build();
    const auto grasps = annotate_grasps(in, p, 2);
    ASSERT_FALSE(grasps.empty());
    expect_valid_grasps(in, grasps, p);
    for (const Grasp& g : grasps) {
        EXPECT_LT(g.contact_a[2], cap_bottom) << "contact on the stem";
        EXPECT_LT(g.contact_b[2], cap_bottom) << "contact on the stem";
    }
}

// True if a jaw end of the rectangle lies on a pixel of an instance other than the
// support and the grasped object.
bool jaw_on_other_instance(const Grasp& g, const std::vector<uint8_t>& mask, const Intrinsics& k) {
    for (const uint8_t id : jaw_instances(g, mask, k))
        if (id != kSupportInstance && id != g.object) return true;
    return false;
}

TEST(Annotate, JawsMustNotCoverAnotherObjectsPixels) {
    // A 3 mm plate 2 mm from a 6 cm tall box: fingers lowered beside the box stay above the
    // plate (no collision in 3D), but the rectangles' jaws would cover the plate in the mask,
    // which the paper's mask pruning forbids.
    const Vec3f box_half(0.02f, 0.02f, 0.03f), plate_half(0.04f, 0.04f, 0.0015f);
    TestScene s;
    s.add_object(box_at(box_half, pose({-0.02, 0.0, kSupportZ - box_half.z()})), 1);
    s.add_object(box_at(plate_half, pose({0.042, 0.0, kSupportZ - plate_half.z()})), 2);
    const AnnotateInput& in = s.build();
    const AnnotateParams p = fine_tiles();
    const auto grasps = annotate_grasps(in, p, 13);
    ASSERT_FALSE(grasps.empty());
    expect_valid_grasps(in, grasps, p);
    for (const Grasp& g : grasps)
        EXPECT_FALSE(jaw_on_other_instance(g, s.mask(), in.intrinsics)) << "object " << g.object;
}

TEST(Annotate, NeverGraspsTheInsideOfAU) {
    // Thin arms (2 mm, thinner than the finger clearance) 3 cm apart: the inner faces face each
    // other, so a pair across the gap would put both fingers outside the arms; only the
    // signed friction-cone test rejects it.
    const float arm = 0.001f, gap_half = 0.015f, length_half = 0.02f, height_half = 0.015f;
    const double z = kSupportZ - height_half;
    Mesh u = box_at({arm, length_half, height_half}, pose({-gap_half - arm, 0.0, z}));
    u.append(box_at({arm, length_half, height_half}, pose({gap_half + arm, 0.0, z})));
    u.append(box_at({gap_half + 2 * arm, 0.0025f, height_half}, pose({0.0, length_half + 0.0025, z})));
    TestScene s;
    s.add_object(u, 1);
    const AnnotateInput& in = s.build();
    const AnnotateParams p = fine_tiles();
    const auto grasps = annotate_grasps(in, p, 17);
    ASSERT_FALSE(grasps.empty());
    expect_valid_grasps(in, grasps, p);  // signed test: inward normals along the contact line
    for (const Grasp& g : grasps)
        // (Pinching an arm or the base wall is fine; pushing the inner faces apart is not.)
        EXPECT_FALSE(std::abs(std::abs(g.contact_a[0]) - gap_half) < 1e-5f &&
                     std::abs(std::abs(g.contact_b[0]) - gap_half) < 1e-5f)
            << "across the gap at y = " << g.contact_a[1];
}

TEST(Annotate, NoGraspNarrowerThanMinOpening) {
    // A standing tube with a 3 mm wall (a mug without handle or bottom): besides grasps across
    // its 9 cm diameter, a pair from the outer to the inner surface of the wall is antipodal,
    // and narrow fingers leave room for one finger inside. No gripper closes on 3 mm.
    const double outer = 0.045, inner = 0.042, half_height = 0.02;
    Mesh tube = revolve_loop({{inner, -half_height}, {outer, -half_height}, {outer, half_height},
                              {inner, half_height}}, 64, 2 * kPi);
    tube.transform(pose({0.0, 0.0, kSupportZ - half_height}));
    TestScene s;
    s.add_object(tube, 1);
    const AnnotateInput& in = s.build();
    AnnotateParams p = fine_tiles();
    p.candidates_per_object = 1000;  // a pair across the wall needs two candidates ~1 mm apart
    p.finger_width = 0.01f;          // fits inside the 84 mm bore beside the wall
    auto across_the_wall = [&](const std::vector<Grasp>& grasps) {
        int count = 0;
        for (const Grasp& g : grasps) count += (contact_b(g) - contact_a(g)).norm() < 0.005f;
        return count;
    };
    AnnotateParams pinching = p;
    pinching.min_opening = 0.001f;
    const auto pinches = annotate_grasps(in, pinching, 8);
    expect_valid_grasps(in, pinches, pinching);
    EXPECT_GT(across_the_wall(pinches), 0) << "control: with a 1 mm limit the wall is pinched";
    ASSERT_GE(p.min_opening, 0.005f);
    const auto grasps = annotate_grasps(in, p, 8);
    ASSERT_FALSE(grasps.empty());
    expect_valid_grasps(in, grasps, p);
    for (const Grasp& g : grasps) {
        const float distance = (contact_b(g) - contact_a(g)).norm();
        EXPECT_GE(distance, p.min_opening);
        // The only antipodal pairs wider than the wall are across the diameter, oblique by at
        // most the friction angle.
        EXPECT_GT(distance, 2 * outer * std::cos(std::atan(p.friction)) - 1e-3);
    }
}

TEST(Annotate, AtMostOneRectangleCentrePerTile) {
    const Vec3f half(0.05f, 0.02f, 0.015f);
    TestScene s;
    s.add_object(box_at(half, pose({0, 0, kSupportZ - half.z()}, 0.1)), 1);
    s.add_object(cylinder_at(0.02f, 0.03f, 32, pose({-0.12, 0.05, kSupportZ - 0.03})), 2);
    const AnnotateInput& in = s.build();
    AnnotateParams p;
    auto tiles_used = [&](const AnnotateParams& params) {
        const auto grasps = annotate_grasps(in, params, 4);
        expect_valid_grasps(in, grasps, params);
        std::set<int> tiles;
        for (const Grasp& g : grasps) {
            const int tx = int((g.center_x + 0.5) * params.tiles_x / in.intrinsics.width);
            const int ty = int((g.center_y + 0.5) * params.tiles_y / in.intrinsics.height);
            EXPECT_TRUE(tiles.insert(ty * params.tiles_x + tx).second) << "two centres in one tile";
        }
        return grasps.size();
    };
    p.tiles_x = 64;
    p.tiles_y = 48;
    const size_t fine = tiles_used(p);
    p.tiles_x = 8;
    p.tiles_y = 6;
    const size_t coarse = tiles_used(p);
    EXPECT_GE(coarse, 2u);
    EXPECT_GT(fine, coarse) << "coarser tiles must prune more";
    p.tiles_x = 64;
    p.tiles_y = 48;
    p.max_grasps = 3;
    EXPECT_EQ(tiles_used(p), 3u);
}

TEST(Annotate, ThreeObjectsNeverShareAGrasp) {
    // Three boxes in a row, 2.5 cm apart (room for one finger): a pair across two neighbours
    // would be antipodal, so only the per-object pairing keeps them out; the jaws must not
    // cover a neighbour either.
    const Vec3f half(0.02f, 0.03f, 0.015f);
    TestScene s;
    for (int i = 0; i < 3; ++i)
        s.add_object(box_at(half, pose({-0.065 + 0.065 * i, 0.0, kSupportZ - half.z()})), 1 + i);
    const AnnotateInput& in = s.build();
    AnnotateParams p;
    const auto grasps = annotate_grasps(in, p, 21);
    ASSERT_FALSE(grasps.empty());
    expect_valid_grasps(in, grasps, p);  // both contacts lie on the grasp's own object
    std::set<int> grasped;
    for (const Grasp& g : grasps) {
        grasped.insert(g.object);
        for (const uint8_t id : jaw_instances(g, s.mask(), in.intrinsics))
            EXPECT_TRUE(id == kSupportInstance || id == g.object) << "jaw of object " << g.object << " on " << int(id);
    }
    EXPECT_GE(grasped.size(), 2u);
}

// The random objects (unions of overlapping convex pieces, hidden faces inside) get
// grasps that pass the same checks, resting in random orientations on the support.
TEST(Annotate, RandomObjectsCarryValidGrasps) {
    int labelled = 0;
    const AnnotateParams p;
    for (uint64_t seed = 0; seed < 32; ++seed) {
        SCOPED_TRACE("seed " + std::to_string(seed));
        Rng rng(seed);
        Mesh mesh = make_procedural_object(kRandomFamily, rng).mesh;
        const Eigen::Quaterniond q = uniform_rotation(rng);
        mesh.transform(Eigen::Affine3d(q));
        const double lowest = mesh.bounds().max().z();  // the side facing the support (+z)
        mesh.transform(pose({0.0, 0.0, kSupportZ - lowest}));
        TestScene s;
        s.add_object(mesh, 1);
        const AnnotateInput& in = s.build();
        const auto grasps = annotate_grasps(in, p, seed);
        expect_valid_grasps(in, grasps, p);
        labelled += !grasps.empty();
    }
    // 46 of 64 seeds were labelled when this was written: the large ones (up to 20 cm)
    // are often wider than the 10 cm gripper in every direction.
    EXPECT_GE(labelled, 18) << "random objects without a single grasp in most poses";
}

// ---- The finger test of any rectangle (rectangle_blocker, behind sgg_sample_finger_test) ----

// A rectangle across the x axis of the scene, centred at camera-frame (x, y), opening `gap`
// metres at depth z: in pixels at that depth.
struct MetricRectangle {
    float center_x, center_y, angle, opening;
};
MetricRectangle rectangle_at(const Intrinsics& k, double x, double y, double gap, double z, double angle = 0.0) {
    const Eigen::Vector2d c = k.project(Vec3d(x, y, z));
    return {float(c.x()), float(c.y()), float(angle), float(gap * k.fx / z)};
}

int32_t blocker_of(const AnnotateInput& in, const AnnotateParams& p, const MetricRectangle& r, double z) {
    return rectangle_blocker(in, p, r.center_x, r.center_y, r.angle, r.opening, float(z));
}

TEST(FingerTest, ARectangleAcrossAnIsolatedBoxIsClear) {
    const Vec3f half(0.02f, 0.03f, 0.015f);
    TestScene s;
    s.add_object(box_at(half, pose({0.0, 0.0, kSupportZ - half.z()})), 1);
    const AnnotateInput& in = s.build();
    const AnnotateParams p;
    const double mid = kSupportZ - half.z();  // the fingers descend to the box's mid-height
    EXPECT_EQ(blocker_of(in, p, rectangle_at(in.intrinsics, 0, 0, 2 * half.x() + 0.01, mid), mid), kNoBlocker);
    // Across the box's 6 cm side too (the gripper opens 10 cm), at any angle about the centre.
    EXPECT_EQ(blocker_of(in, p, rectangle_at(in.intrinsics, 0, 0, 2 * half.y() + 0.01, mid, kPi / 2), mid), kNoBlocker);
    // Narrower than the box: the fingers come down on its top face.
    EXPECT_EQ(blocker_of(in, p, rectangle_at(in.intrinsics, 0, 0, 2 * half.x() - 0.01, mid), mid), 1);
    // Deeper than the support: the fingers meet the support plane.
    EXPECT_EQ(blocker_of(in, p, rectangle_at(in.intrinsics, 0, 0, 2 * half.x() + 0.01, kSupportZ + 0.01),
                         kSupportZ + 0.01),
              kSupportInstance);
}

TEST(FingerTest, AFingerBetweenTwoObjectsMeetsTheNeighbour) {
    // Two 4 cm boxes 1 cm apart along x: a rectangle across box 1 whose far finger (1 cm thick
    // by default) lands in the 1 cm gap's far side, on box 2; centred wide enough on box 1
    // alone, it is clear.
    const Vec3f half(0.02f, 0.02f, 0.015f);
    TestScene s;
    s.add_object(box_at(half, pose({-0.025, 0.0, kSupportZ - half.z()})), 1);
    s.add_object(box_at(half, pose({0.025, 0.0, kSupportZ - half.z()})), 2);
    const AnnotateInput& in = s.build();
    const AnnotateParams p;
    const double mid = kSupportZ - half.z();
    EXPECT_EQ(blocker_of(in, p, rectangle_at(in.intrinsics, -0.025, 0, 0.046, mid), mid), 2);
    // Across y instead, the fingers stand beside box 1 only.
    EXPECT_EQ(blocker_of(in, p, rectangle_at(in.intrinsics, -0.025, 0, 0.046, mid, kPi / 2), mid), kNoBlocker);
}

TEST(FingerTest, ARectangleStraddlingAWallMeetsTheWall) {
    // A bin wall at x in [0, 1 cm], 4 cm high; a box touching it from -x. A rectangle across
    // the box along x puts a finger into the wall; along y it is clear.
    const Vec3f half(0.02f, 0.02f, 0.015f);
    TestScene s;
    s.add_object(box_at(half, pose({-half.x(), 0.0, kSupportZ - half.z()})), 1);
    s.add_obstacle(box_at({0.005f, 0.1f, 0.02f}, pose({0.005, 0.0, kSupportZ - 0.02})), kBinInstance);
    const AnnotateInput& in = s.build();
    const AnnotateParams p;
    const double mid = kSupportZ - half.z();
    EXPECT_EQ(blocker_of(in, p, rectangle_at(in.intrinsics, -half.x(), 0, 2 * half.x() + 0.01, mid), mid), kBinInstance);
    EXPECT_EQ(blocker_of(in, p, rectangle_at(in.intrinsics, -half.x(), 0, 2 * half.y() + 0.01, mid, kPi / 2), mid),
              kNoBlocker);
}

TEST(FingerTest, LabelledGraspsPassAtTheirContactsDepth) {
    // The annotator's own labels on three objects and in front of a wall, tested as
    // rectangles at the shallower contact's depth, are clear.
    TestScene s;
    s.add_object(box_at({0.02f, 0.03f, 0.015f}, pose({-0.06, 0.0, kSupportZ - 0.015}, 0.4)), 1);
    s.add_object(cylinder_at(0.02f, 0.04f, 32, pose({0.02, 0.03, kSupportZ - 0.02}, 1.1, kPi / 2)), 2);
    s.add_object(sphere_at(0.025f, 32, {0.05, -0.05, kSupportZ - 0.025}), 3);
    s.add_obstacle(box_at({0.005f, 0.2f, 0.04f}, pose({0.12, 0.0, kSupportZ - 0.04})), kBinInstance);
    const AnnotateInput& in = s.build();
    const AnnotateParams p;
    const std::vector<Grasp> grasps = annotate_grasps(in, p, 5);
    ASSERT_GE(grasps.size(), 5u);
    for (const Grasp& g : grasps) {
        const float depth = std::min(g.contact_a[2], g.contact_b[2]);
        EXPECT_EQ(rectangle_blocker(in, p, g.center_x, g.center_y, g.angle, g.opening, depth), kNoBlocker)
            << "labelled grasp of object " << g.object << " at (" << g.center_x << ", " << g.center_y << ")";
    }
}

TEST(Annotate, DeterministicFromSeed) {
    TestScene s;
    s.add_object(sphere_at(0.03f, 32, {0.0, 0.0, kSupportZ - 0.03}), 1);
    s.add_object(box_at({0.02f, 0.03f, 0.02f}, pose({0.1, 0.0, kSupportZ - 0.02}, 0.5)), 2);
    const AnnotateInput& in = s.build();
    const AnnotateParams p;
    const auto first = annotate_grasps(in, p, 1234), again = annotate_grasps(in, p, 1234);
    const auto other = annotate_grasps(in, p, 1235);
    ASSERT_FALSE(first.empty());
    ASSERT_EQ(first.size(), again.size());
    EXPECT_EQ(std::memcmp(first.data(), again.data(), first.size() * sizeof(Grasp)), 0);
    EXPECT_TRUE(first.size() != other.size() ||
                std::memcmp(first.data(), other.data(), first.size() * sizeof(Grasp)) != 0);
}

TEST(Annotate, RejectsBadParametersNamingTheField) {
    TestScene s;
    s.add_object(box_at({0.02f, 0.02f, 0.02f}, pose({0, 0, 0.53})), 1);
    const AnnotateInput& in = s.build();
    const float nan = std::nanf("");
    const std::vector<std::pair<std::string, std::function<void(AnnotateParams&)>>> bad = {
        {"candidates_per_object", [](AnnotateParams& p) { p.candidates_per_object = 1; }},
        {"friction", [](AnnotateParams& p) { p.friction = 0; }},
        {"friction", [nan](AnnotateParams& p) { p.friction = nan; }},
        {"normal_tolerance_deg", [](AnnotateParams& p) { p.normal_tolerance_deg = 91; }},
        {"line_tolerance_deg", [](AnnotateParams& p) { p.line_tolerance_deg = -1; }},
        {"gripper_max_opening", [](AnnotateParams& p) { p.gripper_max_opening = 0; }},
        {"finger_width", [](AnnotateParams& p) { p.finger_width = -0.01f; }},
        {"finger_thickness", [nan](AnnotateParams& p) { p.finger_thickness = nan; }},
        {"opening_margin", [](AnnotateParams& p) { p.opening_margin = -0.1f; }},
        {"jaw_fraction", [](AnnotateParams& p) { p.jaw_fraction = 0; }},
        {"tiles_x", [](AnnotateParams& p) { p.tiles_x = 0; }},
        {"tiles_y", [](AnnotateParams& p) { p.tiles_y = -3; }},
        {"weight_distance", [](AnnotateParams& p) { p.weight_distance = -1; }},
        {"weight_antipodality", [](AnnotateParams& p) { p.weight_antipodality = 1e9f; }},
        {"max_grasps", [](AnnotateParams& p) { p.max_grasps = 0; }},
        {"min_opening", [](AnnotateParams& p) { p.min_opening = -0.001f; }},
        {"min_opening", [nan](AnnotateParams& p) { p.min_opening = nan; }},
        {"min_opening", [](AnnotateParams& p) { p.min_opening = p.gripper_max_opening; }},
    };
    for (const auto& [field, spoil] : bad) {
        AnnotateParams p;
        spoil(p);
        expect_error(kInvalidArgument, "annotation." + field, [&] { annotate_grasps(in, p, 0); });
    }
    AnnotateInput no_scene = in;
    no_scene.scene = nullptr;
    expect_error(kNullPointer, "scene", [&] { annotate_grasps(no_scene, AnnotateParams{}, 0); });
    AnnotateInput bad_id = in;
    bad_id.objects[0].instance_id = kBinInstance;
    expect_error(kInvalidArgument, "instance_id", [&] { annotate_grasps(bad_id, AnnotateParams{}, 0); });
}

// Contacts 99.9 mm apart once gave a 119.8 mm rectangle for a 100 mm gripper.
// With a 5 cm gripper and boxes 3.5 to 4.9 cm across, every rectangle (in metres: the
// projected finger gap scaled back by the contact distance) stays within 5 cm, and contacts
// with no room for the 1 mm finger clearance inside it are no grasp.
TEST(Annotate, RectangleNeverWiderThanTheGripper) {
    AnnotateParams p = fine_tiles();  // many rectangles per box
    p.gripper_max_opening = 0.05f;
    int grasps_seen = 0;
    for (float width : {0.035f, 0.040f, 0.045f, 0.047f, 0.0485f, 0.049f}) {
        const Vec3f half(0.5f * width, 0.03f, 0.012f);
        TestScene s;
        s.add_object(box_at(half, pose({0.01, -0.01, kSupportZ - half.z()}, 0.3)), 1);
        const AnnotateInput& in = s.build();
        const auto grasps = annotate_grasps(in, p, 11);
        expect_valid_grasps(in, grasps, p);
        for (const Grasp& g : grasps) {
            const Vec3f a = contact_a(g), b = contact_b(g);
            EXPECT_LE((b - a).norm(), p.gripper_max_opening - 0.002 + 1e-6) << "box " << width;
        }
        grasps_seen += int(grasps.size());
        if (width <= 0.045f) {
            EXPECT_FALSE(grasps.empty()) << "a " << width << " m box fits a 5 cm gripper";
        }
        if (width >= 0.0485f) {
            EXPECT_TRUE(grasps.empty()) << "no room for the fingers around a " << width << " m box";
        }
    }
    EXPECT_GT(grasps_seen, 10);
}

// Finger boxes once poked up to 1.75 mm into the grasped object above the
// contact, in features thinner than the 4 mm spacing of the finger rays. A block with a
// 1.2 mm thin fin along its top that sticks out 8 mm beyond both side faces: a finger
// lowered next to a contact within 11 mm of the fin (half the finger width plus the fin)
// would hit it. No grasp may have a finger box that overlaps the fin, and grasps far from
// it remain.
TEST(Annotate, FingersNeverEnterAThinFinAboveTheContact) {
    const float half_x = 0.02f, half_y = 0.04f, half_z = 0.012f;
    const float fin_half_y = 0.0006f, fin_half_x = half_x + 0.008f, fin_half_z = 0.003f;
    const float top = kSupportZ - 2 * half_z;  // camera z of the block's top face
    AnnotateParams p = fine_tiles();
    p.candidates_per_object = 600;
    int checked = 0;
    for (float fin_y : {0.0f, 0.0013f, 0.0027f, 0.0041f}) {
        Mesh block = box_at(Vec3f(half_x, half_y, half_z), pose({0, 0, kSupportZ - half_z}));
        block.append(box_at(Vec3f(fin_half_x, fin_half_y, fin_half_z), pose({0, fin_y, top - fin_half_z})));
        TestScene s;
        s.add_object(block, 1);
        const AnnotateInput& in = s.build();
        const auto grasps = annotate_grasps(in, p, 3);
        ASSERT_FALSE(grasps.empty()) << "fin at y = " << fin_y;
        for (const Grasp& g : grasps) {
            const Vec3f a = contact_a(g), b = contact_b(g);
            if (a.z() < top || b.z() < top) continue;  // a grasp of the fin itself
            const double clearance = finger_clearance((b - a).norm(), p);
            for (int k = 0; k < 2; ++k) {
                // The finger's footprint (from `clearance` outside the contact, away from the
                // other contact, finger_width across) against the fin's (|x| < fin_half_x,
                // |y - fin_y| < fin_half_y); the fin lies above every contact on the sides.
                const Vec3f contact = k == 0 ? a : b, other = k == 0 ? b : a;
                const Eigen::Vector2d out = (contact - other).head<2>().cast<double>().normalized();
                const Eigen::Vector2d across(-out.y(), out.x());
                bool overlaps = false;
                for (int i = 0; i <= 50 && !overlaps; ++i)
                    for (int j = 0; j <= 100 && !overlaps; ++j) {
                        const Eigen::Vector2d q = contact.head<2>().cast<double>() +
                                                  (clearance + p.finger_thickness * i / 50.0) * out +
                                                  p.finger_width * (j / 100.0 - 0.5) * across;
                        overlaps = std::abs(q.x()) < fin_half_x - 1e-5 && std::abs(q.y() - fin_y) < fin_half_y - 1e-5;
                    }
                EXPECT_FALSE(overlaps) << "fin at y = " << fin_y << ": a finger at contact (" << contact.transpose()
                                       << ") enters the fin";
                ++checked;
            }
        }
    }
    EXPECT_GT(checked, 20);
}
