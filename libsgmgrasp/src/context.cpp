#include "context.hpp"

#include <chrono>

#include "config.hpp"
#include "error.hpp"
#include "mesh_io.hpp"
#include "procedural.hpp"
#include "rng.hpp"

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

ObjectSource object_source_of(const sgg_config& c, std::string& warnings) {
    ObjectSource source;
    source.from_meshes = c.object_source == SGG_OBJECTS_MESH_DIR;
    source.detail = c.procedural_detail;
    for (int32_t f = 0; f < kFamilyCount; ++f)
        if (c.family_mask & (uint64_t(1) << f)) source.families.push_back(f);
    if (!source.from_meshes) return source;
    for (const auto& file : list_mesh_files(c.mesh_dir)) {
        std::vector<std::string> file_warnings;
        source.meshes.push_back(std::make_shared<const Mesh>(
            load_mesh_file(file, c.mesh_scale, c.mesh_normalize_size, &file_warnings)));
        for (const auto& w : file_warnings) warnings += w + "\n";
    }
    return source;
}

// What a sample reports of each object: its instance, family, poses and material.
std::vector<SampleObject> sample_objects(const Scene& scene, const Iso3d& world_from_camera) {
    const Iso3d camera_from_world = world_from_camera.inverse();
    std::vector<SampleObject> objects;
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        const SceneObject& obj = scene.objects[i];
        SampleObject rec;
        rec.instance = int32_t(i + 1);
        rec.family_id = obj.family_id;
        rec.params = obj.params;
        rec.pose_world = obj.pose_world;
        rec.pose_camera = camera_from_world * obj.pose_world;
        rec.triangle_count = uint32_t(obj.mesh->triangle_count());
        rec.material = obj.material;
        objects.push_back(rec);
    }
    return objects;
}

}  // namespace

Context::Context(const sgg_config& config)
    : views_per_scene_(uint32_t(validated(config).views_per_scene)),
      intrinsics_(intrinsics_of(config)),
      scene_params_(scene_params_of(config)),
      physics_params_(physics_params_of(config)),
      viewpoint_params_(viewpoint_params_of(config)),
      render_settings_(render_settings_of(config)),
      annotate_(config.annotate != 0),
      annotate_params_(annotate_params_of(config)),
      source_(object_source_of(config, warnings)),
      device_(config.threads),
      projector_(projector_of(config)) {
    if (config.matcher != SGG_MATCHER_NONE) matcher_ = std::make_unique<StereoMatcher>(matcher_params_of(config));
}

Context::~Context() = default;

const Scene& Context::scene_for(uint64_t scene_index, double& physics_ms, double& scene_ms) {
    physics_ms = scene_ms = 0;
    if (cached_scene_index_ && *cached_scene_index_ == scene_index) return cached_scene_;
    cached_scene_index_.reset();
    auto t0 = std::chrono::steady_clock::now();
    Scene scene = build_scene(scene_params_, source_, derive_seed(scene_index, kStreamScene));
    scene_ms = ms_since(t0);
    t0 = std::chrono::steady_clock::now();
    cached_scene_warnings_.clear();
    simulate_drop(scene, physics_params_, device_);
    for (const auto& m : physics_messages()) cached_scene_warnings_ += m + "\n";
    physics_ms = ms_since(t0);
    cached_scene_ = std::move(scene);
    cached_scene_index_ = scene_index;
    return cached_scene_;
}

// What the renderer needs of this view beyond the shared settings.
RenderSettings Context::view_render_settings(uint64_t seed, const Scene& scene,
                                             const Iso3d& world_from_camera) const {
    RenderSettings settings = render_settings_;
    const Vec3d camera_position = world_from_camera.translation();
    // The second light hangs above and beside the camera, like a room light.
    settings.second_light_position = world_from_camera.inverse() * (camera_position + Vec3d(0.4, 0.3, 0.6));
    // Auto exposure, as the sensor's own: the projector's irradiance falls with
    // the squared distance, so the exposure grows with it (relative to kReferenceDistanceM).
    const double aim_distance = std::max(0.1, camera_position.z() - scene.bin.floor_top());
    const double relative_distance = aim_distance / kReferenceDistanceM;
    settings.exposure = render_settings_.exposure * relative_distance * relative_distance;
    settings.noise_seed = derive_seed(seed, kStreamNoise);
    return settings;
}

// The disparity the sensor's matcher finds, and the depth it reports from it.
void Context::match(Sample& out) {
    const Intrinsics& K = out.intrinsics;
    const size_t n = size_t(K.width) * size_t(K.height);
    out.disparity.clear();
    out.depth.clear();
    out.confidence.clear();
    if (!matcher_) return;
    out.disparity.assign(n, 0.0f);
    if (matcher_->has_confidence()) out.confidence.assign(n, 0.0f);
    matcher_->match(out.images.left.data(), size_t(K.width), out.images.right.data(), size_t(K.width),
                    K.width, K.height, out.disparity.data(), size_t(K.width),
                    out.confidence.empty() ? nullptr : out.confidence.data(), size_t(K.width));
    out.depth.assign(n, 0.0f);
    K.depth_from_disparity(out.disparity.data(), n, out.depth.data());
}

void Context::annotate(uint64_t seed, const ViewScene& view, Sample& out) const {
    out.grasps.clear();
    if (!annotate_) return;
    AnnotateInput in;
    in.intrinsics = out.intrinsics;
    for (size_t i = 0; i < view.object_meshes.size(); ++i)
        in.objects.push_back(AnnotateObject{&view.object_meshes[i], int32_t(i + 1)});
    in.scene = &view.rtc;
    in.mask = out.images.mask.data();
    out.grasps = annotate_grasps(in, annotate_params_, derive_seed(seed, kStreamGrasps));
}

void Context::generate(uint64_t seed, Sample& out) {
    const auto t_start = std::chrono::steady_clock::now();
    out.valid = false;
    out.seed = seed;
    out.scene_index = seed / uint64_t(views_per_scene_);
    out.view_index = uint32_t(seed % uint64_t(views_per_scene_));
    out.intrinsics = intrinsics_;

    out.warnings.clear();
    const Scene& scene = scene_for(out.scene_index, out.times.physics, out.times.scene);
    out.physics_settled = scene.settled;
    out.warnings = cached_scene_warnings_;

    auto t0 = std::chrono::steady_clock::now();
    out.world_from_camera = sample_camera_pose(viewpoint_params_, scene, derive_seed(seed, kStreamView));
    ViewScene view(device_);
    assemble_view(scene, out.world_from_camera, view);
    out.objects = sample_objects(scene, out.world_from_camera);
    render_stereo(view.rtc, view.materials, projector_, view_render_settings(seed, scene, out.world_from_camera),
                  out.images);
    out.times.render = ms_since(t0);

    t0 = std::chrono::steady_clock::now();
    match(out);
    out.times.match = ms_since(t0);

    t0 = std::chrono::steady_clock::now();
    annotate(seed, view, out);
    out.times.annotate = ms_since(t0);
    out.times.total = ms_since(t_start);
    out.valid = true;
}

}  // namespace sgg::detail
