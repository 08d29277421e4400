// End-to-end tests of the core pipeline: determinism, geometry, projector
// shadows, physics at rest, mesh loading and config range errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "config.hpp"
#include "context.hpp"
#include "core/ray_scene.hpp"
#include "core/error.hpp"
#include "expect_error.hpp"
#include "scene/mesh_io.hpp"
#include "scene/physics.hpp"
#include "scene/procedural.hpp"
#include "render/stereo_render.hpp"
#include "core/rng.hpp"
#include "render_fixtures.hpp"
#include "scene/scene.hpp"

using namespace sgg::detail;
using sgg::test::expect_error;
using namespace sgg::render_fixtures;

namespace {

sgg_config small_config() {
    sgg_config c = default_config();
    c.width = 256;
    c.height = 192;
    c.focal_px = 217.2;  // same 61 degree field of view as the rc_visard at 640 px
    c.cx = 127.5;
    c.cy = 95.5;
    c.sgm.num_disparities = 64;
    return c;
}

bool same_images(const Sample& a, const Sample& b) {
    return a.images.left == b.images.left && a.images.right == b.images.right &&
           a.images.depth_gt == b.images.depth_gt && a.images.mask == b.images.mask && a.disparity == b.disparity &&
           a.depth == b.depth && a.grasps.size() == b.grasps.size() &&
           (a.grasps.empty() || std::memcmp(a.grasps.data(), b.grasps.data(), a.grasps.size() * sizeof(Grasp)) == 0);
}

}  // namespace

TEST(Pipeline, SameSeedSameBytesAndThreadCountDoesNotMatter) {
    sgg_config c = small_config();
    c.max_objects = 3;
    Context one(c);
    c.threads = 2;
    Context two(c);
    c.threads = 16;
    Context sixteen(c);
    for (uint64_t seed : {3ull, 1234567ull}) {
        Sample a, b, many, again;
        one.generate(seed, a);
        two.generate(seed, b);
        sixteen.generate(seed, many);
        one.generate(seed, again);
        EXPECT_TRUE(same_images(a, b)) << "seed " << seed << ": 1 vs 2 threads differ";
        EXPECT_TRUE(same_images(a, many)) << "seed " << seed << ": 1 vs 16 threads differ";
        EXPECT_TRUE(same_images(a, again)) << "seed " << seed << ": repeat differs";
    }
}

TEST(Pipeline, SkippingViewsWithoutGraspsGivesTheSameBytesOnOneAndTwoThreads) {
    // On two threads the images are shaded beside the annotation, before it is known whether
    // the view is kept: a skipped view must still come out without images or depth, and a
    // kept one as on one thread.
    sgg_config c = small_config();
    c.max_objects = 3;
    c.skip_views_without_grasps = 1;
    Context one(c);
    c.threads = 2;
    Context two(c);
    int skipped = 0, kept = 0;
    for (uint64_t seed = 0; seed < 40 && (skipped == 0 || kept < 2); ++seed) {
        Sample a, b;
        one.generate(seed, a);
        two.generate(seed, b);
        ASSERT_EQ(a.view_skipped, b.view_skipped) << "seed " << seed;
        EXPECT_TRUE(same_images(a, b)) << "seed " << seed << ": 1 vs 2 threads differ";
        if (a.view_skipped) {
            ++skipped;
            EXPECT_TRUE(b.images.left.empty() && b.images.right.empty() && b.depth.empty()) << "seed " << seed;
        } else {
            ++kept;
            EXPECT_FALSE(b.images.left.empty() || b.depth.empty()) << "seed " << seed;
        }
    }
    EXPECT_GT(skipped, 0) << "no view without grasps in 40 seeds: the check needs one";
    EXPECT_GE(kept, 2);
}

TEST(Pipeline, DroppingTheNextSceneAheadChangesNoByte) {
    // On two threads each generation drops the scene of the seed one step on (the step of
    // the last two seeds) beside its own view; a jump elsewhere wastes that drop. Whatever
    // the order, every sample is the one-thread sample of its seed.
    for (int views : {1, 2}) {
        sgg_config c = small_config();
        c.max_objects = 2;
        c.views_per_scene = views;
        Context one(c);
        c.threads = 2;
        Context two(c);
        const uint64_t seeds[] = {0, 1, 2, 5, 8, 11, 7, 7, 3, 4};
        for (size_t k = 0; k < std::size(seeds); ++k) {
            Sample a, b;
            one.generate(seeds[k], a);
            two.generate(seeds[k], b);
            EXPECT_TRUE(same_images(a, b)) << "views " << views << ", seed " << seeds[k];
            EXPECT_EQ(a.physics_settled, b.physics_settled);
            EXPECT_EQ(a.warnings, b.warnings);
            // Seeds 1 (one view a scene) and 2 after steps of 1, 8 and 11 after steps of 3: their
            // scenes were dropped while the seed before was made.
            const bool ahead = (views == 1 && k == 1) || k == 2 || k == 4 || k == 5;
            if (ahead) {
                EXPECT_EQ(b.times.physics, 0.0) << "views " << views << ", seed " << seeds[k];
            }
        }
    }
}

TEST(Pipeline, ASampleOutlivesItsContextThroughEveryAccessor) {
    // The C API lets a sample outlive the context that generated it (sgmgrasp.h). Every
    // accessor, the finger test included, must then answer what it answered before
    // sgg_ctx_free, from what the sample owns (under ASan, `make test-sanitize`, a read of
    // the freed context is an error).
    sgg_config c = small_config();
    c.max_objects = 3;
    int status = 0;
    sgg_ctx* ctx = sgg_ctx_new(&c, &status);
    ASSERT_NE(ctx, nullptr) << sgg_last_error();
    sgg_sample* sample = sgg_sample_new();
    uint64_t seed = 0;
    sgg_sample_info info{};
    for (; seed < 20; ++seed) {
        ASSERT_EQ(sgg_ctx_generate(ctx, seed, sample), SGG_OK) << sgg_ctx_last_error(ctx);
        ASSERT_EQ(sgg_sample_info_get(sample, &info), SGG_OK);
        if (info.grasp_count > 0) break;
    }
    ASSERT_GT(info.grasp_count, 0u) << "no seed below 20 has a grasp";
    struct Answers {
        std::vector<double> info;  // every field of sgg_sample_info
        std::string warnings, last_error;
        std::vector<std::vector<uint8_t>> images;
        std::vector<int> image_status;
        std::vector<double> objects;  // every field of each sgg_object_info
        std::vector<sgg_grasp> grasps;
        std::vector<int32_t> fingers;  // clear, blocker per grasp and depth
    };
    auto ask = [&] {
        Answers a;
        sgg_sample_info info{};
        EXPECT_EQ(sgg_sample_info_get(sample, &info), SGG_OK);
        a.info = {double(info.seed), double(info.scene_index), double(info.view_index), double(info.width),
                  double(info.height), info.fx, info.fy, info.cx, info.cy, info.baseline_m,
                  double(info.object_count), double(info.grasp_count), double(info.physics_settled),
                  info.ms_scene, info.ms_physics, info.ms_render, info.ms_match, info.ms_annotate, info.ms_total};
        a.info.insert(a.info.end(), info.camera_pose, info.camera_pose + 16);
        a.warnings = sgg_sample_warnings(sample);
        for (int32_t kind = SGG_IMAGE_LEFT; kind <= SGG_IMAGE_CONFIDENCE; ++kind) {
            sgg_image image{};
            a.image_status.push_back(sgg_sample_image(sample, kind, &image));
            if (a.image_status.back() != SGG_OK) continue;
            const auto* bytes = static_cast<const uint8_t*>(image.data);
            a.images.emplace_back(bytes, bytes + size_t(image.stride_bytes) * size_t(image.height));
        }
        for (uint32_t i = 0; i < info.object_count; ++i) {
            sgg_object_info o{};
            EXPECT_EQ(sgg_sample_object(sample, i, &o), SGG_OK);
            a.objects.insert(a.objects.end(), {double(o.instance), double(o.family_id), double(o.source),
                                               double(o.triangle_count), double(o.material_dark),
                                               double(o.material_shiny), o.albedo, o.specular, o.specular_exponent});
            a.objects.insert(a.objects.end(), o.params, o.params + 8);
            a.objects.insert(a.objects.end(), o.pose_world, o.pose_world + 16);
            a.objects.insert(a.objects.end(), o.pose_camera, o.pose_camera + 16);
        }
        sgg_object_info past{};
        EXPECT_EQ(sgg_sample_object(sample, info.object_count, &past), SGG_EINVAL);
        const sgg_grasp* grasps = nullptr;
        uint32_t count = 0;
        EXPECT_EQ(sgg_sample_grasps(sample, &grasps, &count), SGG_OK);
        a.grasps.assign(grasps, grasps + count);
        for (const sgg_grasp& g : a.grasps)
            for (float depth : {0.0f, 0.3f, 2.0f}) {
                int32_t clear = -1, blocker = -1;
                a.fingers.push_back(sgg_sample_finger_test(sample, &g, depth, &clear, &blocker));
                a.fingers.push_back(clear);
                a.fingers.push_back(blocker);
            }
        sgg_grasp outside = a.grasps.front();
        outside.center_x = -5;
        EXPECT_EQ(sgg_sample_finger_test(sample, &outside, 0, nullptr, nullptr), SGG_ENULL);
        int32_t clear = 0;
        EXPECT_EQ(sgg_sample_finger_test(sample, &outside, 0, &clear, nullptr), SGG_EINVAL);
        a.last_error = sgg_sample_last_error(sample);
        return a;
    };
    const Answers before = ask();
    sgg_ctx_free(ctx);
    const Answers after = ask();
    EXPECT_EQ(before.info, after.info);
    EXPECT_EQ(before.warnings, after.warnings);
    EXPECT_EQ(before.last_error, after.last_error);
    EXPECT_FALSE(after.last_error.empty());
    EXPECT_EQ(before.image_status, after.image_status);
    EXPECT_EQ(before.images, after.images);
    EXPECT_EQ(before.objects, after.objects);
    ASSERT_EQ(before.grasps.size(), after.grasps.size());
    EXPECT_EQ(std::memcmp(before.grasps.data(), after.grasps.data(), before.grasps.size() * sizeof(sgg_grasp)), 0);
    EXPECT_EQ(before.fingers, after.fingers);
    sgg_sample_free(sample);
}

TEST(Pipeline, DifferentSeedsDiffer) {
    Context ctx(small_config());
    Sample a, b;
    ctx.generate(1, a);
    ctx.generate(2, b);
    EXPECT_NE(a.images.left, b.images.left);
    EXPECT_NE(a.images.depth_gt, b.images.depth_gt);
}

TEST(Pipeline, ViewsOfOneSceneShareObjectPosesButNotTheCamera) {
    sgg_config c = small_config();
    c.views_per_scene = 4;
    c.max_objects = 2;
    Context ctx(c);
    Sample v0, v1, other;
    ctx.generate(8, v0);   // scene 2, view 0
    ctx.generate(9, v1);   // scene 2, view 1 (physics reused)
    ctx.generate(12, other);
    EXPECT_EQ(v0.scene_index, v1.scene_index);
    EXPECT_EQ(v1.times.physics, 0.0);
    ASSERT_EQ(v0.objects.size(), v1.objects.size());
    for (size_t i = 0; i < v0.objects.size(); ++i)
        EXPECT_TRUE(v0.objects[i].pose_world.isApprox(v1.objects[i].pose_world));
    EXPECT_FALSE(v0.world_from_camera.isApprox(v1.world_from_camera));
    EXPECT_NE(v0.scene_index, other.scene_index);
    // A fresh context gives view 1 the same bytes without having seen view 0.
    Context fresh(c);
    Sample v1_fresh;
    fresh.generate(9, v1_fresh);
    EXPECT_TRUE(same_images(v1, v1_fresh));
}

TEST(Geometry, DepthOfAPlaneAtAKnownDistance) {
    const Intrinsics K = centred_intrinsics(160, 120, 150);
    EmbreeDevice device(1);
    EmbreeScene scene(device);
    scene.add_mesh(facing_plane(0.6123), kSupportInstance);
    scene.commit();
    Projector projector(1, 0.5, 2.0, Vec3d(0.0325, 0, 0), K.fx, K.width, K.height, 1.0);
    StereoImages out;
    render_stereo(scene, grey_materials(1), projector, noiseless(K), out);
    for (float z : out.depth_gt) ASSERT_NEAR(z, 0.6123f, 0.0005f);
}

TEST(Geometry, WorldPointProjectsWithDisparityBfOverZ) {
    // A small bright square in front of a dark plane: its column shift between
    // left and right equals b*f/z.
    const Intrinsics K = centred_intrinsics(200, 100, 200, 0.1);
    const double z = 0.5;  // disparity = 0.1 * 200 / 0.5 = 40 px
    EmbreeDevice device(1);
    EmbreeScene scene(device);
    scene.add_mesh(facing_plane(2.0), kSupportInstance);
    Mesh square = facing_plane(z, 0.02);
    scene.add_mesh(square, 1);
    scene.commit();
    SurfaceMaterials materials = grey_materials(2);
    materials.by_geometry[0].albedo = 0.0f;
    materials.by_geometry[1].albedo = 1.0f;
    RenderSettings settings = noiseless(K);
    settings.ambient = 1.0;
    Projector dark(1, 0.5, 2.0, Vec3d(0.05, 0, 0), K.fx, K.width, K.height, 0.0);
    StereoImages out;
    render_stereo(scene, materials, dark, settings, out);
    auto centroid_x = [&](const std::vector<uint8_t>& img) {
        double sum = 0, weight = 0;
        for (int y = 0; y < K.height; ++y)
            for (int x = 0; x < K.width; ++x) {
                const double w = img[size_t(y) * K.width + x];
                sum += w * x;
                weight += w;
            }
        return sum / weight;
    };
    const double disparity = centroid_x(out.left) - centroid_x(out.right);
    EXPECT_NEAR(disparity, K.disparity_at(z), 0.5);
    // And a 3D point projects where Intrinsics::project says: the square's centre.
    const Eigen::Vector2d uv = K.project(Vec3d(0, 0, z));
    EXPECT_NEAR(centroid_x(out.left), uv.x(), 0.5);
}

TEST(Render, ProjectorShadowBesideAnObject) {
    // A box in front of a plane, projector offset to +x: the plane strip just
    // beside the box (seen by the left camera, hidden from the projector) gets no dots.
    const Intrinsics K = centred_intrinsics(200, 150, 180);
    EmbreeDevice device(1);
    EmbreeScene scene(device);
    scene.add_mesh(facing_plane(0.6), kSupportInstance);
    scene.add_mesh(make_box_mesh({0.03, 0.03, 0.03}, {0.0, 0.0, 0.45}), 1);
    scene.commit();
    RenderSettings settings = noiseless(K);
    settings.ambient = 0.0;
    Projector projector(7, 0.5, 1.5, Vec3d(0.08, 0, 0), K.fx, K.width, K.height, 1.0);
    StereoImages out;
    render_stereo(scene, grey_materials(2), projector, settings, out);
    // Column range of the box in the left image at the middle row.
    const int row = K.height / 2;
    int box_left = K.width, box_right = -1;
    for (int x = 0; x < K.width; ++x)
        if (out.mask[size_t(row) * K.width + x] == 1) {
            box_left = std::min(box_left, x);
            box_right = std::max(box_right, x);
        }
    ASSERT_LT(box_left, box_right);
    // The shadow falls on the side away from the projector (left of the box).
    double shadow_sum = 0, lit_sum = 0;
    int n = 0;
    for (int y = row - 10; y <= row + 10; ++y)
        for (int dx = 2; dx <= 6; ++dx) {
            shadow_sum += out.left[size_t(y) * K.width + size_t(box_left - dx)];
            lit_sum += out.left[size_t(y) * K.width + size_t(box_right + dx)];
            ++n;
        }
    EXPECT_LT(shadow_sum / n, 1.0) << "the strip left of the box should be in the projector's shadow";
    EXPECT_GT(lit_sum / n, 20.0) << "the strip right of the box should carry the dot pattern";
}

TEST(Render, PatternFillIsAboutHalf) {
    Projector projector(99, 0.5, 2.5, Vec3d::Zero(), 543, 640, 480, 1.0);
    EXPECT_NEAR(projector.lit_fraction(), 0.5, 0.01);
}

TEST(Physics, AtRestWithoutInterpenetration) {
    EmbreeDevice device(1);
    for (int use_bin = 0; use_bin <= 1; ++use_bin)
        for (uint64_t seed = 0; seed < 6; ++seed) {
            sgg_config c = small_config();
            c.min_objects = 3;
            c.max_objects = 3;
            c.use_bin = use_bin;
            ObjectSource source;
            for (int f = 0; f < kShapeFamilyCount; ++f) source.families.push_back(f);
            Scene scene = build_scene(scene_params_of(c), source, seed);
            simulate_drop(scene, physics_params_of(c), device);
            EXPECT_TRUE(scene.settled) << "seed " << seed << " bin " << use_bin;
            EXPECT_LE(support_penetration(scene), 1e-3) << "seed " << seed;
            // No vertex lies more than 1 mm inside another object or the bin.
            const std::vector<bool> all(scene.objects.size(), true);
            for (size_t a = 0; a < scene.objects.size(); ++a)
                EXPECT_EQ(count_deep_vertices(scene, a, 1e-3, device, all), 0u)
                    << "seed " << seed << " bin " << use_bin << ": object " << a << " penetrates another body";
            for (const auto& obj : scene.objects) {
                const Vec3d p = obj.pose_world.translation();
                EXPECT_LT(p.z(), 0.4) << "objects come to rest near the support";
                if (use_bin) {
                    EXPECT_LT(std::abs(p.x()), c.bin_inner_x / 2) << "inside the bin";
                    EXPECT_LT(std::abs(p.y()), c.bin_inner_y / 2) << "inside the bin";
                }
            }
        }
}

namespace {

std::filesystem::path scratch_dir(const char* name) {
    auto dir = std::filesystem::temp_directory_path() / ("sgmgrasp_test_" + std::string(name));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

void write_obj(const std::filesystem::path& path, const Mesh& m) {
    std::ofstream f(path);
    for (const auto& v : m.vertices) f << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
    for (const auto& t : m.triangles) f << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
}

void write_ascii_stl(const std::filesystem::path& path, const Mesh& m) {
    std::ofstream f(path);
    f << "solid box\n";
    for (size_t i = 0; i < m.triangles.size(); ++i) {
        const Vec3f n = m.face_normal_area(i).normalized();
        f << "facet normal " << n.x() << " " << n.y() << " " << n.z() << "\nouter loop\n";
        for (int k = 0; k < 3; ++k) {
            const Vec3f& v = m.vertices[m.triangles[i][k]];
            f << "vertex " << v.x() << " " << v.y() << " " << v.z() << "\n";
        }
        f << "endloop\nendfacet\n";
    }
    f << "endsolid box\n";
}

void write_ascii_ply(const std::filesystem::path& path, const Mesh& m) {
    std::ofstream f(path);
    f << "ply\nformat ascii 1.0\nelement vertex " << m.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << m.triangles.size()
      << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const auto& v : m.vertices) f << v.x() << " " << v.y() << " " << v.z() << "\n";
    for (const auto& t : m.triangles) f << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
}

}  // namespace

TEST(MeshIo, LoadsObjStlPlyWithScaleAndNormalisation) {
    const auto dir = scratch_dir("formats");
    const Mesh box = make_box_mesh({20, 10, 5});  // millimetres: 40 x 20 x 10
    write_obj(dir / "a.obj", box);
    write_ascii_stl(dir / "b.stl", box);
    write_ascii_ply(dir / "c.ply", box);
    for (const char* name : {"a.obj", "b.stl", "c.ply"}) {
        const Mesh m = load_mesh_file((dir / name).string(), 0.001, 0.0);
        const Eigen::Vector3f size = m.bounds().sizes();
        EXPECT_NEAR(size.x(), 0.040f, 1e-6f) << name;
        EXPECT_NEAR(size.y(), 0.020f, 1e-6f) << name;
        EXPECT_NEAR(m.signed_volume(), 0.04 * 0.02 * 0.01, 1e-9) << name;
        EXPECT_TRUE(check_mesh(m).closed) << name << ": welded back into a closed mesh";
        EXPECT_LT(m.volume_centroid().norm(), 1e-6) << name << ": centred";
        const Mesh n = load_mesh_file((dir / name).string(), 0.001, 0.15);
        EXPECT_NEAR(n.bounds().sizes().maxCoeff(), 0.15f, 1e-5f) << name;
    }
    EXPECT_EQ(list_mesh_files(dir.string()).size(), 3u);
}

TEST(MeshIo, LoadsGltfWritten) {
    // A minimal glTF 2.0 file with an embedded base64 buffer: one triangle... as a
    // closed tetrahedron so the loader's checks pass.
    const auto dir = scratch_dir("gltf");
    // 4 vertices (float32 x3) + 12 indices (uint16), base64 encoded below.
    const float verts[12] = {0, 0, 0, 0.1f, 0, 0, 0, 0.1f, 0, 0, 0, 0.1f};
    const uint16_t idx[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    std::string raw(reinterpret_cast<const char*>(verts), sizeof(verts));
    raw.append(reinterpret_cast<const char*>(idx), sizeof(idx));
    static const char* b64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string enc;
    for (size_t i = 0; i < raw.size(); i += 3) {
        uint32_t n = uint8_t(raw[i]) << 16;
        if (i + 1 < raw.size()) n |= uint8_t(raw[i + 1]) << 8;
        if (i + 2 < raw.size()) n |= uint8_t(raw[i + 2]);
        enc += b64[(n >> 18) & 63];
        enc += b64[(n >> 12) & 63];
        enc += i + 1 < raw.size() ? b64[(n >> 6) & 63] : '=';
        enc += i + 2 < raw.size() ? b64[n & 63] : '=';
    }
    std::ofstream(dir / "tet.gltf")
        << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
        << R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],)"
        << R"("buffers":[{"byteLength":72,"uri":"data:application/octet-stream;base64,)" << enc << R"("}],)"
        << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":24}],)"
        << R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[0.1,0.1,0.1]},)"
        << R"({"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"}]})";
    const Mesh m = load_mesh_file((dir / "tet.gltf").string(), 1.0, 0.0);
    EXPECT_EQ(m.triangle_count(), 4u);
    EXPECT_NEAR(std::abs(m.signed_volume()), 0.1 * 0.1 * 0.1 / 6, 1e-8);
}

TEST(MeshIo, BadFilesGiveErrorsNamingTheFile) {
    const auto dir = scratch_dir("bad");
    std::ofstream(dir / "corrupt.ply") << "ply\nformat ascii 1.0\nelement vertex 99\nthis is not a ply file\n";
    std::ofstream(dir / "flat.obj") << "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";  // collinear: degenerate
    std::ofstream(dir / "empty.obj") << "# nothing\n";
    for (const char* name : {"corrupt.ply", "flat.obj", "empty.obj"}) {
        try {
            load_mesh_file((dir / name).string(), 1.0, 0.0);
            ADD_FAILURE() << name << " loaded";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
            EXPECT_TRUE(e.status() == kIo || e.status() == kBadMesh) << e.what();
        }
    }
    expect_error(kIo, "missing.stl", [&] { load_mesh_file((dir / "missing.stl").string(), 1.0, 0.0); });
    const auto empty_dir = scratch_dir("empty_dir");
    EXPECT_THROW(list_mesh_files(empty_dir.string()), Error);
    sgg_config c = small_config();
    c.object_source = SGG_OBJECTS_MESH_DIR;
    const std::string bad_dir = dir.string();
    c.mesh_dir = bad_dir.c_str();
    expect_error(kBadMesh, ".ply", [&] { Context ctx(c); });  // a directory of broken meshes
}

TEST(MeshIo, MeshDirectoryDrivesTheScene) {
    const auto dir = scratch_dir("scene_meshes");
    write_obj(dir / "box.obj", make_box_mesh({0.03, 0.02, 0.015}));
    sgg_config c = small_config();
    c.object_source = SGG_OBJECTS_MESH_DIR;
    const std::string d = dir.string();
    c.mesh_dir = d.c_str();
    Context ctx(c);
    EXPECT_EQ(ctx.mesh_count(), 1);
    Sample s;
    ctx.generate(5, s);
    ASSERT_EQ(s.objects.size(), 1u);
    EXPECT_EQ(s.objects[0].triangle_count, 12u);
    size_t object_pixels = 0;
    for (auto m : s.images.mask) object_pixels += m == 1;
    EXPECT_GT(object_pixels, 50u);
}

// A batch on 3 threads gives every seed the bytes of a one-sample call on 1 thread: seeds
// out of order, repeated, and consecutive views of one scene (views_per_scene 2), with meshes
// from a folder mixed in (the lanes share the loaded meshes).
TEST(Pipeline, BatchGivesEachSeedTheBytesOfOneSampleAtATime) {
    const auto dir = scratch_dir("batch_meshes");
    write_obj(dir / "box.obj", make_box_mesh({0.03, 0.02, 0.015}));
    const std::string d = dir.string();
    sgg_config c = small_config();
    c.max_objects = 3;
    c.views_per_scene = 2;
    c.object_source = SGG_OBJECTS_MIXED;
    c.source_weight_meshes = 1.0;
    c.mesh_dir = d.c_str();
    Context reference(c);
    c.threads = 3;
    Context batched(c);
    const std::vector<uint64_t> seeds = {7, 6, 40, 41, 3, 3, 1234567, 12, 13, 2};
    std::vector<Sample> samples(seeds.size());
    std::vector<Sample*> out;
    for (Sample& s : samples) out.push_back(&s);
    for (int round = 0; round < 2; ++round) {  // the second round reuses the lanes and the samples
        batched.generate_batch(seeds.data(), seeds.size(), out.data());
        for (size_t i = 0; i < seeds.size(); ++i) {
            Sample one;
            reference.generate(seeds[i], one);
            ASSERT_TRUE(samples[i].valid);
            EXPECT_EQ(samples[i].seed, seeds[i]);
            EXPECT_TRUE(same_images(samples[i], one)) << "round " << round << ", seed " << seeds[i];
        }
    }
    size_t from_mesh = 0, procedural = 0;  // the batch drew from both sources
    for (const Sample& sample : samples)
        for (const SampleObject& o : sample.objects) (o.from_mesh ? from_mesh : procedural)++;
    EXPECT_GT(from_mesh, 0u);
    EXPECT_GT(procedural, 0u);
    // An empty batch does nothing; a one-seed batch runs on the context itself.
    batched.generate_batch(seeds.data(), 0, nullptr);
    Sample single;
    Sample* single_out[] = {&single};
    batched.generate_batch(seeds.data(), 1, single_out);
    Sample one;
    reference.generate(seeds[0], one);
    EXPECT_TRUE(same_images(single, one));
}

TEST(Config, EveryRangeErrorNamesItsField) {
    struct Case {
        const char* field;
        void (*set)(sgg_config&);
    };
    const Case cases[] = {
        {"width", [](sgg_config& c) { c.width = 5000; }},
        {"height", [](sgg_config& c) { c.height = 0; }},
        {"focal_px", [](sgg_config& c) { c.focal_px = NAN; }},
        {"cx", [](sgg_config& c) { c.cx = -1; }},
        {"cy", [](sgg_config& c) { c.cy = 1e9; }},
        {"baseline_m", [](sgg_config& c) { c.baseline_m = 0; }},
        {"min_objects", [](sgg_config& c) { c.min_objects = 0; }},
        {"max_objects", [](sgg_config& c) { c.max_objects = 17; }},
        {"min_objects", [](sgg_config& c) { c.min_objects = 3; c.max_objects = 2; }},
        {"object_source", [](sgg_config& c) { c.object_source = 5; }},
        {"family_mask", [](sgg_config& c) { c.family_mask = 0; }},
        {"family_mask", [](sgg_config& c) { c.family_mask = uint64_t(1) << 60; }},
        {"procedural_detail", [](sgg_config& c) { c.procedural_detail = 2; }},
        {"mesh_dir", [](sgg_config& c) { c.object_source = SGG_OBJECTS_MESH_DIR; }},
        {"mesh_scale", [](sgg_config& c) { c.mesh_scale = -1; }},
        {"mesh_normalize_size", [](sgg_config& c) { c.mesh_normalize_size = 7; }},
        {"use_bin", [](sgg_config& c) { c.use_bin = 2; }},
        {"bin_inner_x", [](sgg_config& c) { c.bin_inner_x = 0.01; }},
        {"bin_wall", [](sgg_config& c) { c.bin_wall = 1; }},
        {"views_per_scene", [](sgg_config& c) { c.views_per_scene = 0; }},
        {"drop_height_max", [](sgg_config& c) { c.drop_height_max = INFINITY; }},
        {"physics_step_s", [](sgg_config& c) { c.physics_step_s = 1; }},
        {"physics_time_limit_s", [](sgg_config& c) { c.physics_time_limit_s = 0; }},
        {"camera_distance_min", [](sgg_config& c) { c.camera_distance_min = 0.9; c.camera_distance_max = 0.5; }},
        {"camera_tilt_max_deg", [](sgg_config& c) { c.camera_tilt_max_deg = 95; }},
        {"projector_fill", [](sgg_config& c) { c.projector_fill = 1.0; }},
        {"projector_dot_px", [](sgg_config& c) { c.projector_dot_px = 0; }},
        {"ambient", [](sgg_config& c) { c.ambient = -0.1; }},
        {"exposure", [](sgg_config& c) { c.exposure = 0; }},
        {"read_noise", [](sgg_config& c) { c.read_noise = NAN; }},
        {"supersampling", [](sgg_config& c) { c.supersampling = 9; }},
        {"threads", [](sgg_config& c) { c.threads = 0; }},
        {"matcher", [](sgg_config& c) { c.matcher = 9; }},
        {"annotate", [](sgg_config& c) { c.annotate = 3; }},
        {"num_disparities", [](sgg_config& c) { c.sgm.num_disparities = 100; }},
        {"p2", [](sgg_config& c) { c.sgm.p2 = c.sgm.p1 - 1; }},
        {"census_width", [](sgg_config& c) { c.sgm.census_width = 11; }},
    };
    for (const auto& tc : cases) {
        sgg_config c = default_config();
        tc.set(c);
        expect_error(kInvalidArgument, tc.field, [&] { validate_config(c); });
    }
    EXPECT_NO_THROW(validate_config(default_config()));
}
