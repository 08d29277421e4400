#include "context.hpp"

#include <chrono>

#include "config.hpp"
#include "error.hpp"
#include "mesh_io.hpp"
#include "physics.hpp"
#include "procedural.hpp"
#include "rng.hpp"
#include "sgbm_opencv.hpp"
#include "viewpoint.hpp"

namespace sgg::detail {

namespace {

enum SampleStream : uint64_t { kStreamScene = 11, kStreamView = 12, kStreamNoise = 13, kStreamGrasps = 14 };

double ms_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

const sgg_config& validated(const sgg_config& config) {
    validate_config(config);
    return config;
}

Projector make_projector(const sgg_config& c) {
    return Projector(c.projector_pattern_seed, c.projector_fill, c.projector_dot_px,
                     Vec3d(c.projector_offset_m, 0, 0), c.focal_px, c.width, c.height, c.projector_power);
}

// Support plane as a large quad (two triangles) around the aim point; big
// enough to fill the view at the largest distance and tilt.
Mesh support_quad(const Vec3d& centre, double half) {
    Mesh m;
    m.vertices = {Vec3f(float(centre.x() - half), float(centre.y() - half), 0.0f),
                  Vec3f(float(centre.x() + half), float(centre.y() - half), 0.0f),
                  Vec3f(float(centre.x() + half), float(centre.y() + half), 0.0f),
                  Vec3f(float(centre.x() - half), float(centre.y() + half), 0.0f)};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

}  // namespace

Context::Context(const sgg_config& config)
    : config_(validated(config)), device_(config.threads), projector_(make_projector(config)) {
    source_.kind = config_.object_source;
    source_.detail = config_.procedural_detail;
    for (int32_t f = 0; f < kFamilyCount; ++f)
        if (config_.family_mask & (uint64_t(1) << f)) source_.families.push_back(f);
    if (config_.object_source == SGG_OBJECTS_MESH_DIR) {
        mesh_dir_ = config_.mesh_dir;
        for (const auto& file : list_mesh_files(mesh_dir_))
        {
            std::vector<std::string> file_warnings;
            source_.meshes.push_back(std::make_shared<const Mesh>(
                load_mesh_file(file, config_.mesh_scale, config_.mesh_normalize_size, &file_warnings)));
            for (const auto& w : file_warnings) warnings += w + "\n";
        }
    }
    config_.mesh_dir = mesh_dir_.empty() ? nullptr : mesh_dir_.c_str();
    if (config_.matcher == SGG_MATCHER_SGM) matcher_ = std::make_unique<SgmMatcher>(sgm_params_of(config_));
}

Context::~Context() = default;

const Scene& Context::scene_for(uint64_t scene_index, double& physics_ms, double& scene_ms) {
    physics_ms = scene_ms = 0;
    if (cached_scene_index_ && *cached_scene_index_ == scene_index) return cached_scene_;
    cached_scene_index_.reset();
    auto t0 = std::chrono::steady_clock::now();
    Scene scene = build_scene(config_, source_, derive_seed(scene_index, kStreamScene));
    scene_ms = ms_since(t0);
    t0 = std::chrono::steady_clock::now();
    cached_scene_warnings_.clear();
    simulate_drop(scene, physics_params_of(config_), device_);
    for (const auto& m : physics_messages()) cached_scene_warnings_ += m + "\n";
    physics_ms = ms_since(t0);
    cached_scene_ = std::move(scene);
    cached_scene_index_ = scene_index;
    return cached_scene_;
}

void Context::generate(uint64_t seed, Sample& out) {
    const auto t_start = std::chrono::steady_clock::now();
    out.valid = false;
    out.seed = seed;
    out.scene_index = seed / uint64_t(config_.views_per_scene);
    out.view_index = uint32_t(seed % uint64_t(config_.views_per_scene));
    out.intrinsics = intrinsics_of(config_);
    const Intrinsics& K = out.intrinsics;

    out.warnings.clear();
    const Scene& scene = scene_for(out.scene_index, out.times.physics, out.times.scene);
    out.physics_settled = scene.settled;
    out.warnings = cached_scene_warnings_;

    // Viewpoint and the scene geometry in the left camera frame.
    auto t0 = std::chrono::steady_clock::now();
    out.world_from_camera = sample_camera_pose(config_, scene, derive_seed(seed, kStreamView));
    const Iso3d camera_from_world = out.world_from_camera.inverse();
    EmbreeScene rtc(device_);
    SurfaceMaterials materials;
    materials.support = &scene.support;
    materials.world_from_camera = Eigen::Affine3f(out.world_from_camera.matrix().cast<float>());
    auto add = [&](const Mesh& world_mesh, int32_t instance, const Material& m, bool textured) {
        Mesh cam = world_mesh;
        cam.transform(Eigen::Affine3d(camera_from_world.matrix()));
        const unsigned id = rtc.add_mesh(cam, instance);
        if (materials.by_geometry.size() <= id) {
            materials.by_geometry.resize(id + 1);
            materials.textured_support.resize(id + 1, false);
        }
        materials.by_geometry[id] = m;
        materials.textured_support[id] = textured;
        return cam;
    };
    const Vec3d camera_position = out.world_from_camera.translation();
    add(support_quad(camera_position, 4.0), kSupportInstance, Material{}, true);
    Material bin_material;
    bin_material.albedo = 0.35f;
    bin_material.specular = 0.1f;
    bin_material.specular_exponent = 20.0f;
    // The bin floor is a support surface (mask 0, like the plane); the walls are
    // the bin (mask 255), which grasps must keep their jaws clear of.
    const std::vector<Mesh> bin_parts = scene.bin.parts();
    for (size_t i = 0; i < bin_parts.size(); ++i)
        add(bin_parts[i], i == Bin::kFloorIndex ? kSupportInstance : kBinInstance, bin_material, false);

    std::vector<Mesh> object_meshes_cam;
    object_meshes_cam.reserve(scene.objects.size());
    out.objects.clear();
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        const SceneObject& obj = scene.objects[i];
        Mesh world = *obj.mesh;
        world.transform(Eigen::Affine3d(obj.pose_world.matrix()));
        object_meshes_cam.push_back(add(world, int32_t(i + 1), obj.material, false));
        SampleObject rec;
        rec.instance = int32_t(i + 1);
        rec.family_id = obj.family_id;
        rec.params = obj.params;
        rec.pose_world = obj.pose_world;
        rec.pose_camera = camera_from_world * obj.pose_world;
        rec.triangle_count = uint32_t(obj.mesh->triangle_count());
        rec.material = obj.material;
        out.objects.push_back(rec);
    }
    rtc.commit();

    RenderSettings settings;
    settings.intrinsics = K;
    settings.ambient = config_.ambient;
    settings.second_light = config_.second_light != 0;
    settings.second_light_power = config_.second_light_power;
    // The second light hangs above and beside the camera, like a room light.
    settings.second_light_position = camera_from_world * (camera_position + Vec3d(0.4, 0.3, 0.6));
    // Auto exposure, as the sensor's own: the projector's irradiance falls with
    // the squared distance, so the exposure grows with it (relative to kReferenceDistanceM).
    const double aim_distance = std::max(0.1, out.world_from_camera.translation().z() - scene.bin.floor_top());
    const double relative_distance = aim_distance / kReferenceDistanceM;
    settings.exposure = config_.exposure * relative_distance * relative_distance;
    settings.gain = config_.gain;
    settings.shot_noise = config_.shot_noise;
    settings.read_noise = config_.read_noise;
    settings.supersampling = config_.supersampling;
    settings.threads = config_.threads;
    settings.noise_seed = derive_seed(seed, kStreamNoise);
    render_stereo(rtc, materials, projector_, settings, out.images);
    out.times.render = ms_since(t0);

    // Matching: disparity, then the depth the sensor reports, z = b*f/D, 0 where unmatched.
    t0 = std::chrono::steady_clock::now();
    const size_t n = size_t(K.width) * size_t(K.height);
    out.disparity.clear();
    out.depth.clear();
    out.confidence.clear();
    if (config_.matcher != SGG_MATCHER_NONE) {
        out.disparity.assign(n, 0.0f);
        if (config_.matcher == SGG_MATCHER_SGM) {
            out.confidence.assign(n, 0.0f);
            matcher_->match(out.images.left.data(), size_t(K.width), out.images.right.data(), size_t(K.width),
                            K.width, K.height, out.disparity.data(), size_t(K.width), out.confidence.data(),
                            size_t(K.width));
        } else {
            sgbm_match(out.images.left.data(), size_t(K.width), out.images.right.data(), size_t(K.width), K.width,
                       K.height, sgbm_params_of(config_), out.disparity.data(), size_t(K.width));
        }
        out.depth.assign(n, 0.0f);
        const float bf = float(K.baseline * K.fx);
        for (size_t i = 0; i < n; ++i)
            if (out.disparity[i] > 0) out.depth[i] = bf / out.disparity[i];
    }
    out.times.match = ms_since(t0);

    t0 = std::chrono::steady_clock::now();
    out.grasps.clear();
    if (config_.annotate) {
        AnnotateInput in;
        in.intrinsics = K;
        for (size_t i = 0; i < object_meshes_cam.size(); ++i)
            in.objects.push_back(AnnotateObject{&object_meshes_cam[i], int32_t(i + 1)});
        in.scene = &rtc;
        in.mask = out.images.mask.data();
        out.grasps = annotate_grasps(in, annotate_params_of(config_), derive_seed(seed, kStreamGrasps));
    }
    out.times.annotate = ms_since(t0);
    out.times.total = ms_since(t_start);
    out.valid = true;
}

}  // namespace sgg::detail
