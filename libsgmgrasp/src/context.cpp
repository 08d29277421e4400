#include "context.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <optional>

#include "config.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/rng.hpp"
#include "stereo/register_depth.hpp"

namespace sgg::detail {

namespace {

enum SampleStream : uint64_t {
    kStreamScene = 11, kStreamView = 12, kStreamNoise = 13, kStreamGrasps = 14, kStreamColourNoise = 15
};

// Writes the milliseconds from its construction to the end of its scope into `into`.
class StageTimer {
public:
    explicit StageTimer(double& into) : into_(into), start_(std::chrono::steady_clock::now()) {}
    ~StageTimer() {
        into_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
    }
    StageTimer(const StageTimer&) = delete;
    StageTimer& operator=(const StageTimer&) = delete;

private:
    double& into_;
    std::chrono::steady_clock::time_point start_;
};

const sgg_config& validated(const sgg_config& config) {
    validate_config(config);
    return config;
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
        rec.from_mesh = obj.from_mesh;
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

Context::Context(const sgg_config& config) : Context(validated(config), nullptr) {}

Context::Context(const sgg_config& config, const ObjectSource* shared_source)
    : views_per_scene_(uint32_t(config.views_per_scene)),
      intrinsics_(intrinsics_of(config)),
      scene_params_(scene_params_of(config)),
      physics_params_(physics_params_of(config)),
      viewpoint_params_(viewpoint_params_of(config)),
      render_settings_(render_settings_of(config)),
      annotate_(config.annotate != 0),
      skip_views_without_grasps_(config.skip_views_without_grasps != 0),
      annotate_params_(annotate_params_of(config)),
      source_(shared_source ? *shared_source : object_source_of(config, warnings)),
      device_(config.threads),
      projector_(projector_of(config)),
      threads_(config.threads),
      lane_config_(config) {
    sgm_isa_choice();  // a bad SGMGRASP_SGM_ISA is an error whatever the matcher, as a bad SGMGRASP_ISA is
    if (config.matcher != SGG_MATCHER_NONE) matcher_ = std::make_unique<StereoMatcher>(matcher_params_of(config));
    if (config.colour.enabled) colour_camera_ = colour_camera_of(config);
    lane_config_.threads = 1;
    lane_config_.mesh_dir = nullptr;
}

Context::~Context() = default;

Context::PreparedScene Context::prepare_scene(uint64_t index) const {
    PreparedScene prepared;
    prepared.index = index;
    try {
        {
            StageTimer timer(prepared.scene_ms);
            prepared.scene = build_scene(scene_params_, source_, derive_seed(index, kStreamScene));
        }
        StageTimer timer(prepared.physics_ms);
        simulate_drop(prepared.scene, physics_params_, device_);
        for (const auto& m : physics_messages()) prepared.warnings += m + "\n";
    } catch (...) {
        prepared.failure = std::current_exception();
    }
    return prepared;
}

const Context::PreparedScene& Context::scene_for(uint64_t scene_index, double& physics_ms, double& scene_ms) {
    physics_ms = scene_ms = 0;
    if (!(cached_scene_ && cached_scene_->index == scene_index)) {
        if (scene_ahead_ && scene_ahead_->index == scene_index) {
            cached_scene_ = std::move(scene_ahead_);  // dropped beside the last generation
        } else {
            cached_scene_.reset();
            PreparedScene prepared = prepare_scene(scene_index);
            physics_ms = prepared.physics_ms;
            scene_ms = prepared.scene_ms;
            cached_scene_ = std::move(prepared);
        }
        scene_ahead_.reset();
    }
    if (cached_scene_->failure) {
        const std::exception_ptr failure = cached_scene_->failure;
        cached_scene_.reset();  // asked again, it is tried again
        std::rethrow_exception(failure);
    }
    return *cached_scene_;
}

std::optional<uint64_t> Context::scene_ahead(uint64_t seed) const {
    if (threads_ < 2) return std::nullopt;
    const uint64_t step = last_seed_ && seed > *last_seed_ ? seed - *last_seed_ : 1;
    const uint64_t next = seed + step;
    if (next < seed || next / views_per_scene_ == seed / views_per_scene_) return std::nullopt;
    return next / views_per_scene_;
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

// The disparity the sensor's matcher finds, and the depth it reports from it (none for a
// skipped view).
void Context::match(Sample& out) {
    const Intrinsics& K = out.intrinsics;
    const size_t n = size_t(K.width) * size_t(K.height);
    out.disparity.clear();
    out.depth.clear();
    out.confidence.clear();
    if (out.view_skipped || !matcher_) return;
    out.disparity.assign(n, 0.0f);
    if (matcher_->has_confidence()) out.confidence.assign(n, 0.0f);
    matcher_->match(out.images.left.data(), size_t(K.width), out.images.right.data(), size_t(K.width),
                    K.width, K.height, out.disparity.data(), size_t(K.width),
                    out.confidence.empty() ? nullptr : out.confidence.data(), size_t(K.width));
    out.depth.assign(n, 0.0f);
    K.depth_from_disparity(out.disparity.data(), n, out.depth.data());
    if (!colour_camera_) return;
    const Intrinsics& colour = out.colour_intrinsics;
    out.depth_registered.assign(size_t(colour.width) * size_t(colour.height), 0.0f);
    register_depth(K, out.depth.data(), colour, colour_camera_->position, out.depth_registered.data());
}

void Context::render_colour_view(uint64_t seed, const ViewScene& view, const RenderSettings& settings, Sample& out) {
    if (!colour_camera_) return;
    RenderSettings colour = settings;
    colour.noise_seed = derive_seed(seed, kStreamColourNoise);
    render_colour(view.rtc, view.materials, *colour_camera_, colour, colour_buffers_, out.colour);
}

void Context::annotate(uint64_t seed, const ViewScene& view, Sample& out) const {
    out.grasps.clear();
    if (!annotate_) return;
    out.grasps = annotate_grasps(annotate_input(view, out.intrinsics, out.images.mask.data()), annotate_params_,
                                 derive_seed(seed, kStreamGrasps));
}

void Context::generate(uint64_t seed, Sample& out) {
    StageTimer total(out.times.total);
    out.valid = false;
    out.view.reset();
    out.seed = seed;
    out.scene_index = seed / uint64_t(views_per_scene_);
    out.view_index = uint32_t(seed % uint64_t(views_per_scene_));
    out.intrinsics = intrinsics_;
    out.colour_enabled = colour_camera_.has_value();
    out.colour_intrinsics = colour_camera_ ? colour_camera_->intrinsics : Intrinsics{};
    out.colour_position = colour_camera_ ? colour_camera_->position : Vec3d::Zero();
    out.colour = ColourImages{};
    out.depth_registered.clear();
    out.warnings.clear();

    const PreparedScene& prepared = scene_for(out.scene_index, out.times.physics, out.times.scene);
    const Scene& scene = prepared.scene;
    out.physics_settled = scene.settled;
    out.warnings = prepared.warnings;
    const std::optional<uint64_t> next_scene = scene_ahead(seed);
    last_seed_ = seed;
    if (!next_scene) {
        generate_view(seed, scene, out);
        return;
    }
    // The next scene's drop on one thread beside this view, which the others share: the
    // drop is serial, so one sample at a time would otherwise leave a core idle for it.
    std::optional<PreparedScene> ahead;
    parallel_pair([&] { generate_view(seed, scene, out); }, [&] { ahead = prepare_scene(*next_scene); }, threads_);
    scene_ahead_ = std::move(ahead);
}

void Context::generate_view(uint64_t seed, const Scene& scene, Sample& out) {
    auto view = std::make_shared<ViewScene>(device_);
    RenderSettings settings;              // read by `render` until the images are shaded
    // The images in a step of their own where they may be skipped or shaded beside the
    // annotation; else in one pass with the geometry, which saves a pass over the left view.
    std::optional<StereoRender> render;
    {
        StageTimer timer(out.times.render);  // the view, its scene and the stereo pair (or its geometry)
        out.world_from_camera = sample_camera_pose(viewpoint_params_, scene, derive_seed(seed, kStreamView));
        assemble_view(scene, out.world_from_camera, *view);
        out.objects = sample_objects(scene, out.world_from_camera);
        settings = view_render_settings(seed, scene, out.world_from_camera);
        if (skip_views_without_grasps_ || threads_ > 1) {
            render.emplace(view->rtc, view->materials, projector_, settings, render_buffers_);
            render->geometry(out.images);
        } else {
            render_stereo(view->rtc, view->materials, projector_, settings, render_buffers_, out.images);
        }
    }
    double images_ms = 0;
    bool matched = false;
    out.view_skipped = false;
    const auto annotate_view = [&] {
        StageTimer timer(out.times.annotate);  // reads the view and the mask, not the images
        annotate(seed, *view, out);
    };
    const auto shade = [&] {
        StageTimer timer(images_ms);
        if (render) render->images(out.images);  // (else shaded with the geometry)
        render_colour_view(seed, *view, settings, out);
    };
    if (threads_ > 1) {
        // The annotation runs on one thread beside the images' shading and, unless a view
        // without grasps is to be skipped (which waits for the annotation), the match; those
        // take the annotation's thread too once it is done. Where views are skipped, the
        // images of a skipped view are shaded for nothing: the cost of keeping both busy.
        parallel_pair(
            [&] {
                shade();
                if (skip_views_without_grasps_) return;
                StageTimer timer(out.times.match);
                match(out);
                matched = true;
            },
            annotate_view, threads_);
    } else {
        annotate_view();
        if (!(skip_views_without_grasps_ && out.grasps.empty())) shade();
    }
    out.times.render += images_ms;
    out.view_skipped = skip_views_without_grasps_ && out.grasps.empty();
    if (out.view_skipped) {
        out.images.left.clear();
        out.images.right.clear();
        out.colour = ColourImages{};
    }
    if (!matched) {
        StageTimer timer(out.times.match);
        match(out);
    }
    out.view = std::move(view);
    out.annotate_params = annotate_params_;
    out.valid = true;
}

void Context::generate_batch(const uint64_t* seeds, size_t count, Sample* const* out) {
    for (size_t i = 0; i < count; ++i) out[i]->valid = false;  // a failed batch leaves none half-valid
    // Runs of consecutive seeds that share a scene: the units the lanes take, in order.
    std::vector<size_t> run_starts;
    for (size_t i = 0; i < count; ++i)
        if (i == 0 || seeds[i] / views_per_scene_ != seeds[i - 1] / views_per_scene_) run_starts.push_back(i);
    run_starts.push_back(count);
    const size_t runs = run_starts.size() - 1;
    const int lanes = int(std::min(size_t(threads_), runs));
    if (lanes <= 1) {
        for (size_t i = 0; i < count; ++i) generate(seeds[i], *out[i]);
        return;
    }
    while (lanes_.size() < size_t(lanes)) lanes_.push_back(std::unique_ptr<Context>(new Context(lane_config_, &source_)));
    // Each lane takes the next run when it is free; every sample depends only on its seed,
    // so which lane makes it does not change its bytes.
    std::atomic<size_t> next_run{0};
    parallel_for(lanes, lanes, [&](int lane) {
        for (size_t run = next_run++; run < runs; run = next_run++)
            for (size_t i = run_starts[run]; i < run_starts[run + 1]; ++i) lanes_[size_t(lane)]->generate(seeds[i], *out[i]);
    });
}

}  // namespace sgg::detail
