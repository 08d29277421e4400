// The depth the simulated sensor delivers, on rendered scenes: SGM depth agrees
// with ground truth where it is valid, is exactly 0 where it is not, and fails
// more on dark and shiny objects and in projector shadows (like for like).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "config.hpp"
#include "context.hpp"
#include "render/stereo_render.hpp"
#include "render_fixtures.hpp"
#include "scene/scene.hpp"
#include "stereo/sgm.hpp"

using namespace sgg::detail;
using namespace sgg::render_fixtures;

namespace {

sgg_config sensor_config() {
    sgg_config c = default_config();  // full rc_visard65 resolution: the error bound is about this sensor
    c.annotate = 0;
    c.threads = 2;
    return c;
}

double median(std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
}

// Fraction of object pixels (mask 1..K) where the SGM depth is invalid.
double invalid_on_objects(const Sample& s) {
    size_t object = 0, invalid = 0;
    const int strip = s.intrinsics.width > 200 ? 128 : 0;  // ignore the blind left strip
    for (int y = 0; y < s.intrinsics.height; ++y)
        for (int x = strip; x < s.intrinsics.width; ++x) {
            const size_t i = size_t(y) * s.intrinsics.width + x;
            const uint8_t m = s.images.mask[i];
            if (m == 0 || m == kBinInstance) continue;
            ++object;
            invalid += s.depth[i] == 0.0f;
        }
    return object ? double(invalid) / double(object) : 0.0;
}

}  // namespace

TEST(SensorModel, SgmDepthMatchesGroundTruthWhereValidAndIsZeroElsewhere) {
    Context ctx(sensor_config());
    for (uint64_t seed : {1ull, 2ull, 3ull, 4ull}) {
        Sample s;
        ctx.generate(seed, s);
        std::vector<double> rel;
        size_t valid = 0;
        for (size_t i = 0; i < s.depth.size(); ++i) {
            if (s.disparity[i] == 0.0f) {
                ASSERT_EQ(s.depth[i], 0.0f) << "unmatched pixels are exactly 0";
                continue;
            }
            ++valid;
            if (s.images.depth_gt[i] > 0) rel.push_back(std::abs(s.depth[i] - s.images.depth_gt[i]) / s.images.depth_gt[i]);
        }
        ASSERT_GT(valid, s.depth.size() / 2) << "seed " << seed;
        EXPECT_LE(median(rel), 0.01) << "seed " << seed << ": median |SGM - GT| / GT";
        // The blind strip on the left stays invalid.
        const int strip = s.intrinsics.width > 0 ? 127 : 0;
        for (int y = 0; y < s.intrinsics.height; y += 7)
            for (int x = 0; x < strip; ++x) ASSERT_EQ(s.depth[size_t(y) * s.intrinsics.width + x], 0.0f);
    }
}

TEST(SensorModel, DarkAndShinyObjectsFailMoreThanMatteOnes) {
    // The same scenes and viewpoints (materials use their own random stream),
    // only the material class changes.
    sgg_config matte = sensor_config();
    matte.dark_probability = 0;
    matte.shiny_probability = 0;
    sgg_config dark = matte;
    dark.dark_probability = 1;
    sgg_config shiny = matte;
    shiny.shiny_probability = 1;
    Context matte_ctx(matte), dark_ctx(dark), shiny_ctx(shiny);
    double matte_sum = 0, dark_sum = 0, shiny_sum = 0;
    for (uint64_t seed = 10; seed < 16; ++seed) {
        Sample a, b, c;
        matte_ctx.generate(seed, a);
        dark_ctx.generate(seed, b);
        shiny_ctx.generate(seed, c);
        ASSERT_EQ(a.images.depth_gt, b.images.depth_gt) << "like for like: same geometry";
        matte_sum += invalid_on_objects(a);
        dark_sum += invalid_on_objects(b);
        shiny_sum += invalid_on_objects(c);
    }
    EXPECT_GT(dark_sum, matte_sum + 0.3) << "dark: " << dark_sum / 6 << " matte: " << matte_sum / 6;
    EXPECT_GT(shiny_sum, matte_sum) << "shiny: " << shiny_sum / 6 << " matte: " << matte_sum / 6;
}

TEST(SensorModel, ProjectorShadowsAreUnmatched) {
    // A box in front of a plane: SGM fails in the projector's shadow beside the
    // box far more often than on the lit plane.
    const Intrinsics K = centred_intrinsics(SGG_TEST_MEDIUM_WIDTH, SGG_TEST_MEDIUM_HEIGHT, SGG_TEST_MEDIUM_FOCAL_PX);
    EmbreeDevice device(1);
    EmbreeScene scene(device);
    scene.add_mesh(facing_plane(0.7), kSupportInstance);
    scene.add_mesh(make_box_mesh({0.04, 0.05, 0.1}, {0.0, 0.0, 0.55}), 1);
    scene.commit();
    RenderSettings settings;
    settings.intrinsics = K;
    settings.ambient = 0.02;
    // Projector well to the right, so its shadow falls left of the box.
    Projector projector(3, 0.5, 2.0, Vec3d(0.12, 0, 0), K.fx, K.width, K.height, 1.0);
    StereoImages out;
    render_stereo(scene, grey_materials(2), projector, settings, out);
    SgmParams p;
    p.num_disparities = 64;
    SgmMatcher matcher(p);
    std::vector<float> disparity(size_t(K.width) * K.height);
    matcher.match(out.left.data(), size_t(K.width), out.right.data(), size_t(K.width), K.width, K.height,
                  disparity.data(), size_t(K.width), nullptr, 0);
    // Shadow pixels on the plane: no direct path to the projector. Compared like for
    // like: pixels whose whole census window (9 x 7) is in the shadow, or is lit.
    std::vector<int8_t> state(size_t(K.width) * K.height, -1);  // -1 other, 0 lit, 1 shadow
    for (int y = 0; y < K.height; ++y)
        for (int x = 0; x < K.width; ++x) {
            const size_t i = size_t(y) * K.width + x;
            if (out.mask[i] != kSupportInstance) continue;
            const Vec3f dir = Vec3f(float((x - K.cx) / K.fx), float((y - K.cy) / K.fy), 1.0f).normalized();
            const Vec3f p3 = dir * (out.depth_gt[i] / dir.z());
            const Vec3f to_proj = projector.position() - p3;
            state[i] = scene.occluded(p3, to_proj.normalized(), 1e-4f, to_proj.norm() * 0.999f) ? 1 : 0;
        }
    size_t shadow = 0, shadow_invalid = 0, lit = 0, lit_invalid = 0;
    for (int y = 20; y < K.height - 20; ++y)
        for (int x = 80; x < K.width - 10; ++x) {
            const int8_t s = state[size_t(y) * K.width + x];
            if (s < 0) continue;
            bool uniform = true;
            for (int wy = -3; wy <= 3 && uniform; ++wy)
                for (int wx = -4; wx <= 4 && uniform; ++wx)
                    uniform = state[size_t(y + wy) * K.width + x + wx] == s;
            if (!uniform) continue;
            const bool in_shadow = s == 1;
            (in_shadow ? shadow : lit) += 1;
            (in_shadow ? shadow_invalid : lit_invalid) += disparity[size_t(y) * K.width + x] == 0.0f;
        }
    ASSERT_GT(shadow, 200u);
    const double shadow_rate = double(shadow_invalid) / double(shadow);
    const double lit_rate = double(lit_invalid) / double(lit);
    EXPECT_GT(shadow_rate, 0.5) << "shadow pixels should mostly be unmatched";
    EXPECT_LT(lit_rate, 0.1);
    EXPECT_GT(shadow_rate, 5 * lit_rate);
}
