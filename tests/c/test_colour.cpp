// The colour camera (render/colour_render) and the depth registered to it
// (stereo/register_depth): the registration's geometry on its own and against the colour
// camera's ground truth, what the colour image sees and does not see, and that turning it on
// changes no other byte.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "config.hpp"
#include "context.hpp"
#include "expect_error.hpp"
#include "stereo/register_depth.hpp"

using namespace sgg::detail;
using sgg::test::expect_error;

namespace {

Intrinsics camera(int32_t width, int32_t height, double focal) {
    Intrinsics K;
    K.width = width;
    K.height = height;
    K.fx = K.fy = focal;
    K.cx = 0.5 * width - 0.5;
    K.cy = 0.5 * height - 0.5;
    return K;
}

// A D435 scaled down for speed: its IR pair at 212 x 120 and its RGB sensor at 480 x 270, both
// fields of view kept, the RGB sensor 15 mm to the left of the left imager.
sgg_config small_d435() {
    sgg_config c = default_config();
    apply_sensor_preset(c, SGG_SENSOR_REALSENSE_D435);
    c.width = 212;
    c.height = 120;
    c.focal_px = 430.14 / 4;
    c.cx = 105.5;
    c.cy = 59.5;
    c.sgm.num_disparities = 32;
    c.colour.enabled = 1;
    c.colour.width = 480;
    c.colour.height = 270;
    c.colour.focal_px = 1396.8 / 4;
    c.colour.cx = 239.5;
    c.colour.cy = 134.5;
    c.min_objects = c.max_objects = 3;
    return c;
}

}  // namespace

TEST(RegisterDepth, TheSameCameraAtTheSamePlaceIsTheIdentity) {
    const Intrinsics K = camera(64, 48, 55.0);
    std::vector<float> depth(64 * 48), out(64 * 48);
    for (size_t i = 0; i < depth.size(); ++i) depth[i] = i % 7 == 0 ? 0.0f : 0.4f + 0.001f * float(i % 311);
    register_depth(K, depth.data(), K, Vec3d::Zero(), out.data());
    EXPECT_EQ(out, depth);
}

TEST(RegisterDepth, APointLandsWhereTheColourCameraSeesIt) {
    // One valid pixel of a plane at 0.5 m, seen by a camera of twice the focal length and
    // resolution 2 cm to the right and 1 cm behind: its footprint covers the 2 x 2 pixels
    // around its projection, with the depth along the colour camera's axis.
    const Intrinsics from = camera(80, 60, 70.0), to = camera(160, 120, 140.0);
    const Vec3d position(0.02, 0.0, -0.01);
    std::vector<float> depth(80 * 60, 0.0f), out(160 * 120);
    const int u = 50, v = 20;
    depth[size_t(v) * 80 + u] = 0.5f;
    register_depth(from, depth.data(), to, position, out.data());
    const Vec3d p = from.unproject(u, v, 0.5) - position;
    const double pu = to.fx * p.x() / p.z() + to.cx, pv = to.fy * p.y() / p.z() + to.cy;
    int covered = 0;
    for (int y = 0; y < 120; ++y)
        for (int x = 0; x < 160; ++x) {
            if (out[size_t(y) * 160 + x] == 0.0f) continue;
            ++covered;
            EXPECT_NEAR(x, pu, 1.0) << "column " << x;
            EXPECT_NEAR(y, pv, 1.0) << "row " << y;
            EXPECT_FLOAT_EQ(out[size_t(y) * 160 + x], 0.51f);
        }
    // The footprint spans 2 x 2 colour pixels at about 1.02 times the scale: 4 to 9 of them.
    EXPECT_GE(covered, 4);
    EXPECT_LE(covered, 9);
}

TEST(RegisterDepth, TheNearestPointWinsAndNothingLandsOutside) {
    // The colour camera 1 cm to the left of the left one (same intrinsics, f = 35 px): a point
    // at z moves 0.35 / z pixels to the right. Pixel 20 at 0.3 m and pixel 21 at 2.1 m both land
    // on column 21 1/6, so column 21 shows the nearer; pixel 39 at 0.3 m leaves the image.
    const Intrinsics K = camera(40, 30, 35.0);
    const Vec3d position(-0.01, 0.0, 0.0);
    std::vector<float> depth(40 * 30, 0.0f), out(40 * 30);
    depth[15 * 40 + 21] = 2.1f;
    register_depth(K, depth.data(), K, position, out.data());
    EXPECT_FLOAT_EQ(out[15 * 40 + 21], 2.1f);  // alone, the far point lands there
    depth[15 * 40 + 20] = 0.3f;
    depth[15 * 40 + 39] = 0.3f;
    register_depth(K, depth.data(), K, position, out.data());
    EXPECT_FLOAT_EQ(out[15 * 40 + 21], 0.3f);
    EXPECT_EQ(std::count_if(out.begin(), out.end(), [](float z) { return z > 0; }), 1);
}

TEST(Colour, RegisteredGroundTruthMatchesTheColourCamerasOwn) {
    // The left camera's ground-truth depth registered to the colour camera is what the colour
    // camera sees itself, except along occlusion edges (where the two see different
    // surfaces) and within a footprint, whose one depth stands for a slope over about 2 x 2
    // colour pixels (0.1 % of the depth at the median, 0.25 % at the 97th percentile).
    const sgg_config c = small_d435();
    Context ctx(c);
    Sample s;
    ctx.generate(11, s);
    ASSERT_TRUE(s.colour_enabled);
    const Intrinsics& C = s.colour_intrinsics;
    ASSERT_EQ(C.width, 480);
    std::vector<float> registered(size_t(C.width) * size_t(C.height));
    register_depth(s.intrinsics, s.images.depth_gt.data(), C, s.colour_position, registered.data());
    size_t both = 0, agree = 0;
    for (size_t i = 0; i < registered.size(); ++i) {
        if (!(registered[i] > 0 && s.colour.depth_gt[i] > 0)) continue;
        ++both;
        agree += std::abs(registered[i] - s.colour.depth_gt[i]) < 0.005f * s.colour.depth_gt[i];
    }
    EXPECT_GT(both, registered.size() * 9 / 10);  // the left camera's view covers nearly all of it
    EXPECT_GT(agree, both * 97 / 100);
    // The sensor's depth registered: where it lands, the ground truth is close: within the
    // matcher's error, 1.2 % of the depth at the median at this small size, 3 % at the 90th
    // percentile.
    size_t landed = 0, close = 0;
    for (size_t i = 0; i < s.depth_registered.size(); ++i) {
        if (!(s.depth_registered[i] > 0 && s.colour.depth_gt[i] > 0)) continue;
        ++landed;
        close += std::abs(s.depth_registered[i] - s.colour.depth_gt[i]) < 0.05f * s.colour.depth_gt[i];
    }
    EXPECT_GT(landed, both / 2);
    EXPECT_GT(close, landed * 9 / 10);
}

TEST(Colour, TurningItOnChangesNoOtherByteAndTheThreadCountNone) {
    sgg_config c = small_d435();
    c.colour.enabled = 0;
    Context off(c);
    c.colour.enabled = 1;
    Context on(c);
    c.threads = 2;
    Context on_two(c);
    for (uint64_t seed : {4ull, 77ull}) {
        Sample a, b, b2;
        off.generate(seed, a);
        on.generate(seed, b);
        on_two.generate(seed, b2);
        EXPECT_EQ(a.images.left, b.images.left);
        EXPECT_EQ(a.images.right, b.images.right);
        EXPECT_EQ(a.images.depth_gt, b.images.depth_gt);
        EXPECT_EQ(a.depth, b.depth);
        ASSERT_EQ(a.grasps.size(), b.grasps.size());
        EXPECT_TRUE(a.colour.rgb.empty() && a.depth_registered.empty());
        EXPECT_EQ(b.colour.rgb.size(), size_t(480) * 270 * 3);
        EXPECT_EQ(b.colour.rgb, b2.colour.rgb);
        EXPECT_EQ(b.colour.depth_gt, b2.colour.depth_gt);
        EXPECT_EQ(b.depth_registered, b2.depth_registered);
    }
}

TEST(Colour, TheDotsDoNotReachItAndDarkObjectsStayDark) {
    sgg_config c = small_d435();
    c.dark_probability = 1.0;  // every object dark
    Context dark(c);
    c.projector_power = 3.0 * c.projector_power;
    Context brighter_dots(c);
    Sample a, b;
    dark.generate(21, a);
    brighter_dots.generate(21, b);
    EXPECT_NE(a.images.left, b.images.left);  // the IR images see the dots
    EXPECT_EQ(a.colour.rgb, b.colour.rgb);    // the colour camera, behind its IR-cut filter, does not
    // The same scene with no dark object: the materials are drawn alike either way (the
    // support's and the noise's draws are the same), so the pixels whose values differ are the
    // objects'. There the dark objects (albedo 0.008-0.035, the others' 0.2-0.9) stay dark.
    sgg_config lit = small_d435();
    lit.dark_probability = 0.0;
    Context bright(lit);
    Sample b_lit;
    bright.generate(21, b_lit);
    double dark_sum = 0, bright_sum = 0;
    size_t differing = 0;
    for (size_t i = 0; i < a.colour.rgb.size(); ++i) {
        if (a.colour.rgb[i] == b_lit.colour.rgb[i]) continue;
        ++differing;
        dark_sum += a.colour.rgb[i];
        bright_sum += b_lit.colour.rgb[i];
    }
    ASSERT_GT(differing, a.colour.rgb.size() / 50);  // the objects cover a few percent at least
    EXPECT_LT(dark_sum, 0.5 * bright_sum);
}

TEST(Colour, BadColourFieldsNameThemselves) {
    sgg_config c = small_d435();
    c.colour.width = 8;
    expect_error(kInvalidArgument, "colour.width", [&] { validate_config(c); });
    c = small_d435();
    c.colour.cx = 480;
    expect_error(kInvalidArgument, "colour.cx", [&] { validate_config(c); });
    c = small_d435();
    c.colour.width = 0;
    expect_error(kInvalidArgument, "colour.height", [&] { validate_config(c); });
    c = small_d435();
    c.colour.exposure = 0;
    expect_error(kInvalidArgument, "colour.exposure", [&] { validate_config(c); });
    c.colour.enabled = 0;  // off, its fields are not read
    EXPECT_NO_THROW(validate_config(c));
}
