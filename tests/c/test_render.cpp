// The rasterised renderer against the ray-traced one it replaced (reference_render.hpp),
// on many generated views (plane and bin, 1-3 objects): ground-truth depth, instance mask
// and projector shadows must agree; and the rasteriser's fill rule must give every sample
// of a tiled surface to exactly one triangle.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "config.hpp"
#include "core/error.hpp"
#include "core/isa.hpp"
#include "scene/physics.hpp"
#include "scene/procedural.hpp"
#include "render/raster.hpp"
#include "reference_render.hpp"
#include "render/stereo_render.hpp"
#include "render_fixtures.hpp"
#include "scene/scene.hpp"
#include "render/view_scene.hpp"
#include "scene/viewpoint.hpp"

using namespace sgg::detail;
using namespace sgg::render_fixtures;

namespace {

struct Agreement {
    size_t pixels = 0, depth_close = 0, mask_same = 0;
    size_t shadow_reference = 0, shadow_both = 0, shadow_raster = 0;
};

// The four images of two renders of one view, byte for byte (render: its index, for the message).
void expect_same_images(const StereoImages& a, const StereoImages& b, int render) {
    EXPECT_EQ(a.left, b.left) << "render " << render;
    EXPECT_EQ(a.right, b.right) << "render " << render;
    EXPECT_EQ(a.depth_gt, b.depth_gt) << "render " << render;
    EXPECT_EQ(a.mask, b.mask) << "render " << render;
}

// Counts per pixel of one view: depth within 1 mm (both hit, or both miss), the same mask,
// and the projector's shadows, seen in a render with only the projector's light (ambient 0,
// every dot lit, no noise), where a hit pixel is black exactly where the projector does not
// reach it: shadowed, facing away, or outside its field.
void compare_view(const ViewScene& view, const sgg_config& c, Agreement& a) {
    RenderSettings settings = render_settings_of(c);
    settings.shot_noise = settings.read_noise = 0;
    settings.ambient = 0;
    const Projector& projector = projector_of(c);
    const Projector all_lit(1, 1.0, c.projector_dot_px, projector.position().cast<double>(), c.focal_px, c.width,
                            c.height, 1.0);
    StereoImages raster, traced;
    render_stereo(view.rtc, view.materials, all_lit, settings, raster);
    sgg::reference_render::render_stereo_ray_traced(view.rtc, view.materials, all_lit, settings, traced);
    for (size_t i = 0; i < raster.depth_gt.size(); ++i) {
        ++a.pixels;
        const float dr = raster.depth_gt[i], dt = traced.depth_gt[i];
        a.depth_close += (dr > 0) == (dt > 0) && std::abs(dr - dt) <= 1e-3f;
        a.mask_same += raster.mask[i] == traced.mask[i];
        if (dr == 0 || dt == 0) continue;
        const bool shadow_r = raster.left[i] == 0, shadow_t = traced.left[i] == 0;
        a.shadow_reference += shadow_t;
        a.shadow_raster += shadow_r;
        a.shadow_both += shadow_r && shadow_t;
    }
}

}  // namespace

TEST(Render, RasterisedViewsAgreeWithTheRayTracedRenderer) {
    EmbreeDevice device(2);
    Agreement a;
    int views = 0;
    for (int bin = 0; bin < 2; ++bin)
        for (uint64_t seed = 0; seed < 12; ++seed) {
            sgg_config c = medium_mode_config();
            c.use_bin = bin;
            c.min_objects = 1;
            c.max_objects = 3;
            // The shape families. On random objects (concave unions that shadow themselves)
            // the shadow recall is lower, 0.983 when this was written: a same-mesh texel is
            // taken as clear after one exact triangle test (stereo_render.cpp, ShadowMap::lit).
            const auto family = dropped_family_view(c, device, 1000 + seed, 2000 + seed);
            compare_view(family->view, c, a);
            ++views;
        }
    const double depth = double(a.depth_close) / double(a.pixels), mask = double(a.mask_same) / double(a.pixels);
    const double recall = double(a.shadow_both) / double(std::max<size_t>(1, a.shadow_reference));
    const double precision = double(a.shadow_both) / double(std::max<size_t>(1, a.shadow_raster));
    std::printf("%d views, %zu pixels: depth within 1 mm %.5f, mask %.5f; unlit pixels %zu (ray traced), "
                "%zu (rasterised), %zu both: %.4f of the traced, %.4f of the rasterised\n",
                views, a.pixels, depth, mask, a.shadow_reference, a.shadow_raster, a.shadow_both, recall, precision);
    EXPECT_GE(depth, 0.999);
    EXPECT_GE(mask, 0.999);
    ASSERT_GT(a.shadow_reference, a.pixels / 200) << "the views must have shadows to compare";
    EXPECT_GE(recall, 0.99);
    EXPECT_GE(precision, 0.99);
}

TEST(Render, BuffersKeptBetweenRendersGiveTheImagesOfFreshOnes) {
    // The context keeps one RenderBuffers for all its samples. Whatever the renders before
    // left in it (other scenes, other image sizes, the room light's map, supersamples, or
    // none of them), a render must give the bytes of one with buffers of its own.
    EmbreeDevice device(2);
    sgg_config medium = medium_mode_config(), full = default_config(), lit = medium_mode_config();
    full.threads = 2;
    lit.second_light = 1;
    lit.supersampling = 2;
    lit.max_objects = 3;
    RenderBuffers kept;
    int compared = 0;
    for (const sgg_config* c : {&lit, &medium, &full, &lit, &medium}) {
        const auto family = dropped_family_view(*c, device, 3000 + compared, 4000 + compared);
        const RenderSettings settings = render_settings_of(*c);
        StereoImages fresh, reused;
        render_stereo(family->view.rtc, family->view.materials, projector_of(*c), settings, fresh);
        render_stereo(family->view.rtc, family->view.materials, projector_of(*c), settings, kept, reused);
        expect_same_images(fresh, reused, compared);
        ++compared;
    }
}

TEST(Render, AViewOwnsWhatItRendersAfterItsSceneIsReplacedOrFreed) {
    // A sample keeps its view (for the finger test) after the context has dropped another
    // scene or been freed: the view must not refer to the scene it was assembled from. Its
    // support texture is the one thing the shading reads from the scene; here the scene is
    // replaced by one with another texture, then freed, and the view renders the same bytes.
    EmbreeDevice device(2);
    const sgg_config c = medium_mode_config();
    ObjectSource source;
    for (int32_t f = 0; f < kShapeFamilyCount; ++f) source.families.push_back(f);
    auto scene = std::make_unique<Scene>(build_scene(scene_params_of(c), source, 7100));
    simulate_drop(*scene, physics_params_of(c), device);
    ViewScene view(device);
    assemble_view(*scene, sample_camera_pose(viewpoint_params_of(c), *scene, 7200), view);
    const RenderSettings settings = render_settings_of(c);
    const Projector projector = projector_of(c);
    StereoImages before, replaced, freed;
    render_stereo(view.rtc, view.materials, projector, settings, before);
    const std::vector<float> lattice = scene->support.lattice;
    *scene = build_scene(scene_params_of(c), source, 7300);
    ASSERT_NE(scene->support.lattice, lattice) << "the new scene must have another texture";
    render_stereo(view.rtc, view.materials, projector, settings, replaced);
    expect_same_images(before, replaced, 1);
    scene.reset();
    render_stereo(view.rtc, view.materials, projector, settings, freed);
    expect_same_images(before, freed, 2);
}

TEST(Render, TwoStepsGiveTheBytesOfOneRender) {
    // StereoRender's geometry() then images() must write what render_stereo writes, and
    // geometry() alone the same depth and mask, through buffers kept from render to render.
    EmbreeDevice device(2);
    sgg_config medium = medium_mode_config(), lit = medium_mode_config();
    lit.second_light = 1;
    lit.supersampling = 2;
    lit.max_objects = 3;
    RenderBuffers kept;
    int compared = 0;
    for (const sgg_config* c : {&lit, &medium, &lit}) {
        const auto family = dropped_family_view(*c, device, 5000 + compared, 6000 + compared);
        const RenderSettings settings = render_settings_of(*c);
        const Projector projector = projector_of(*c);  // outlives the renders, as StereoRender needs
        StereoImages one, geometry_only, two;
        render_stereo(family->view.rtc, family->view.materials, projector, settings, one);
        StereoRender(family->view.rtc, family->view.materials, projector, settings, kept).geometry(geometry_only);
        EXPECT_EQ(one.depth_gt, geometry_only.depth_gt) << "render " << compared;
        EXPECT_EQ(one.mask, geometry_only.mask) << "render " << compared;
        StereoRender render(family->view.rtc, family->view.materials, projector, settings, kept);
        render.geometry(two);
        render.images(two);
        expect_same_images(one, two, compared);
        ++compared;
    }
}

TEST(Render, FillRuleGivesEverySampleOfATiledQuadToExactlyOneTriangle) {
    // A plane cut into a fan of thin triangles around an off-centre vertex: samples on the
    // shared edges (many, with the vertex on a pixel centre) go to exactly one triangle, so
    // the visibility buffer has no hole, and a second layer behind never shows through.
    Mesh fan;
    const int spokes = 37;
    fan.vertices.push_back(Vec3f(0.0f, 0.0f, 1.0f));  // projects onto pixel (cx, cy) exactly
    for (int k = 0; k < spokes; ++k) {
        const double angle = 2 * M_PI * k / spokes;
        fan.vertices.push_back(Vec3f(float(3 * std::cos(angle)), float(3 * std::sin(angle)), 1.0f));
    }
    for (int k = 0; k < spokes; ++k) fan.triangles.push_back(Eigen::Vector3i(0, 1 + k, 1 + (k + 1) % spokes));
    SceneTriangles tris;
    tris.add_mesh(fan, 0);
    tris.add_mesh(facing_plane(2.0), 1);
    RasterView view;
    view.fx = view.fy = 100;
    view.cx = 40;
    view.cy = 30;
    view.width = 81;
    view.height = 61;
    VisibilityBuffer vis;
    rasterize(tris, view, 0.0, 0.0, 1, vis);
    for (size_t i = 0; i < vis.triangle.size(); ++i) {
        ASSERT_NE(vis.triangle[i], kNoTriangle) << "pixel " << i;
        ASSERT_LT(vis.triangle[i], uint32_t(spokes)) << "the plane behind shows through at pixel " << i;
        ASSERT_NEAR(1.0 / vis.inv_depth[i], 1.0, 1e-12);
    }
    // Each thread count gives the same buffer.
    VisibilityBuffer two;
    rasterize(tris, view, 0.0, 0.0, 2, two);
    EXPECT_EQ(vis.triangle, two.triangle);
    // The AVX2 spans give the same buffer, bit for bit: here, at a sample offset, and where two
    // coincident planes tie in depth everywhere (the lower triangle index wins) behind a
    // smaller fan.
    if (!cpu_supports(CpuIsa::kAvx2)) GTEST_SKIP() << "CPU without AVX2: the AVX2 spans were not compared";
    SceneTriangles ties;
    ties.add_mesh(facing_plane(2.0), 0);
    ties.add_mesh(facing_plane(2.0), 1);
    Mesh small_fan = fan;
    for (Vec3f& vertex : small_fan.vertices) vertex = Vec3f(0.13f + 0.1f * vertex.x(), 0.1f * vertex.y(), 1.5f);
    ties.add_mesh(small_fan, 2);
    for (const SceneTriangles* scene : {&tris, &ties})
        for (const double offset : {0.0, 0.3}) {
            VisibilityBuffer scalar, vector;
            rasterize(*scene, view, offset, -offset, 2, scalar, ShadeIsa::kScalar);
            rasterize(*scene, view, offset, -offset, 2, vector, ShadeIsa::kAvx2);
            EXPECT_EQ(scalar.triangle, vector.triangle) << "offset " << offset;
            EXPECT_EQ(std::memcmp(scalar.inv_depth.data(), vector.inv_depth.data(), scalar.inv_depth.size() * sizeof(double)), 0)
                << "offset " << offset;
        }
    VisibilityBuffer tied;
    rasterize(ties, view, 0.0, 0.0, 1, tied, ShadeIsa::kAvx2);
    size_t fan_pixels = 0, second_plane = 0;  // triangles 0, 1: the first plane; 2, 3: the second
    for (uint32_t t : tied.triangle) {
        fan_pixels += t >= 4;
        second_plane += t == 2 || t == 3;
    }
    EXPECT_EQ(second_plane, 0u) << "of two coincident planes the lower index wins";
    EXPECT_GT(fan_pixels, 20u);
    EXPECT_LT(fan_pixels, tied.triangle.size() / 2);
}

TEST(EmbreeScene, CoincidentHitsGoToTheLowerGeometryAndInvalidRaysAreRefused) {
    // Two copies of one plane: whichever Embree visits first, the hit is geometry 0's, at the
    // distance the library's own test computes.
    EmbreeDevice device(1);
    EmbreeScene scene(device);
    scene.add_mesh(facing_plane(0.5), 1);
    scene.add_mesh(facing_plane(0.5), 2);
    scene.commit();
    for (float x : {-0.3f, 0.0f, 0.01f, 0.25f}) {
        EmbreeScene::Hit hit;
        ASSERT_TRUE(scene.intersect(Vec3f(x, 0.1f, 0.0f), Vec3f(0, 0, 1), 0.0f, 10.0f, hit));
        EXPECT_EQ(hit.geom_id, 0u);
        EXPECT_EQ(hit.t, 0.5f);
    }
    // Every ray is checked before Embree sees it (Debian's Embree asserts on invalid ones).
    const float nan = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(scene.occluded(Vec3f(nan, 0, 0), Vec3f(0, 0, 1), 0.0f, 1.0f), Error);
    EXPECT_THROW(scene.occluded(Vec3f(0, 0, 0), Vec3f(0, 0, 0), 0.0f, 1.0f), Error);
    EXPECT_THROW(scene.occluded(Vec3f(0, 0, 0), Vec3f(0, 0, 1), 2.0f, 1.0f), Error);
    EmbreeScene::Hit hit;
    EXPECT_THROW(scene.intersect(Vec3f(0, 0, 0), Vec3f(0, nan, 1), 0.0f, 1.0f, hit), Error);
}
