// The generation pipeline behind sgg_ctx: scene -> drop -> view -> assemble ->
// render -> annotate -> match -> depth, filling one Sample. The context owns what
// lives across samples: each stage's parameters (translated from the validated
// sgg_config once, by config.cpp), the loaded meshes, the Embree device, the
// projector pattern, the matcher and its buffers, the render's buffers and the last
// dropped scene (reused by the other views of the same scene).
#pragma once

#include <exception>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "annotate/annotate.hpp"
#include "core/camera.hpp"
#include "core/ray_scene.hpp"
#include "scene/physics.hpp"
#include "render/colour_render.hpp"
#include "render/projector.hpp"
#include "render/stereo_render.hpp"
#include "scene/scene.hpp"
#include "stereo/stereo_matcher.hpp"
#include "render/view_scene.hpp"
#include "scene/viewpoint.hpp"
#include "sgmgrasp.h"

namespace sgg::detail {

struct SampleObject {
    int32_t instance = 0;
    int32_t family_id = 0;
    bool from_mesh = false;
    std::array<float, 8> params{};
    Iso3d pose_world = Iso3d::Identity();
    Iso3d pose_camera = Iso3d::Identity();
    uint32_t triangle_count = 0;
    Material material;
};

struct StageTimes {
    double scene = 0, physics = 0, render = 0, match = 0, annotate = 0, total = 0;  // ms
};

struct Sample {
    bool valid = false;
    uint64_t seed = 0;
    uint64_t scene_index = 0;
    uint32_t view_index = 0;
    Intrinsics intrinsics;
    Iso3d world_from_camera = Iso3d::Identity();
    StereoImages images;
    std::vector<float> disparity, depth, confidence;  // empty when not computed
    // With the colour camera on: its intrinsics, image and ground-truth depth, and the depth
    // registered to it (empty where depth is); else all empty.
    bool colour_enabled = false;
    Intrinsics colour_intrinsics;
    Vec3d colour_position = Vec3d::Zero();  // its centre in the left camera frame
    ColourImages colour;
    std::vector<float> depth_registered;
    // No grasps and config.skip_views_without_grasps: the stereo pair was neither shaded
    // nor matched (left, right, disparity, depth and confidence are empty).
    bool view_skipped = false;
    std::vector<SampleObject> objects;
    std::vector<Grasp> grasps;
    // The view's geometry and the context's annotation settings, for finger tests of any
    // rectangle after generation (sgg_sample_finger_test).
    std::shared_ptr<const ViewScene> view;
    AnnotateParams annotate_params;
    bool physics_settled = false;
    StageTimes times;
    std::string warnings;            // one per line: physics engine messages
    mutable std::string last_error;  // reading a const sample may still record why it failed
};

class Context {
public:
    explicit Context(const sgg_config& config);  // validates; loads meshes
    ~Context();
    void generate(uint64_t seed, Sample& out);
    // Generates the sample of seeds[i] into *out[i] for i < count (distinct samples), each
    // byte for byte as generate would, up to `threads` samples at once: one lane per thread,
    // each a copy of the stages on one thread (built on first use, sharing the loaded
    // meshes). The stages of one sample scale poorly past one thread (the drop and the
    // annotation are serial), separate samples scale with the cores. Consecutive seeds of
    // one scene stay on one lane, which reuses the scene's drop.
    void generate_batch(const uint64_t* seeds, size_t count, Sample* const* out);
    int32_t mesh_count() const { return int32_t(source_.meshes.size()); }
    std::string last_error;
    std::string warnings;  // one per line, from loading the meshes

private:
    Context(const sgg_config& config, const ObjectSource* shared_source);  // no validation
    // The stages of generate, in order (assemble_view and the render between view and
    // annotate are stages of their own files). The annotation needs only the view's
    // geometry, so it runs before the stereo pair is shaded and matched, which a view
    // without grasps skips where the config asks.
    // A scene built and dropped, with what its drop reported; or the error that stopped it.
    struct PreparedScene {
        uint64_t index = 0;
        Scene scene;
        std::string warnings;  // physics messages of its drop, one per line
        double scene_ms = 0, physics_ms = 0;
        std::exception_ptr failure;
    };
    // Builds and drops scene `index`. Reads only what no generation changes, and the drop's
    // messages are per thread, so a pool worker may run it beside a generation.
    PreparedScene prepare_scene(uint64_t index) const;
    // The scene of scene_index: the cached one, the one dropped ahead, or a new drop (its
    // times in physics_ms and scene_ms, else 0).
    const PreparedScene& scene_for(uint64_t scene_index, double& physics_ms, double& scene_ms);
    // The scene the next call will most likely ask for, with more than one thread: the
    // seeds are usually asked in steps of one size (a DataLoader worker's stride), so the
    // next seed is this one plus the last step. None where that seed's scene is this one's.
    std::optional<uint64_t> scene_ahead(uint64_t seed) const;
    // Everything of generate after the scene: the view, its stereo pair, grasps and match.
    void generate_view(uint64_t seed, const Scene& scene, Sample& out);
    RenderSettings view_render_settings(uint64_t seed, const Scene& scene,
                                        const Iso3d& world_from_camera) const;
    void annotate(uint64_t seed, const ViewScene& view, Sample& out) const;
    void match(Sample& out);
    // The colour camera's image and depth (nothing without one).
    void render_colour_view(uint64_t seed, const ViewScene& view, const RenderSettings& settings, Sample& out);

    uint32_t views_per_scene_;
    Intrinsics intrinsics_;
    SceneParams scene_params_;
    PhysicsParams physics_params_;
    ViewpointParams viewpoint_params_;
    RenderSettings render_settings_;  // what every view shares
    bool annotate_;
    bool skip_views_without_grasps_;  // views without grasps are neither shaded nor matched
    AnnotateParams annotate_params_;
    ObjectSource source_;
    EmbreeDevice device_;
    Projector projector_;
    std::unique_ptr<StereoMatcher> matcher_;  // none without a matcher
    RenderBuffers render_buffers_;            // kept from sample to sample
    std::optional<ColourCamera> colour_camera_;  // with colour.enabled
    ColourBuffers colour_buffers_;
    std::optional<PreparedScene> cached_scene_;  // the last scene used
    std::optional<PreparedScene> scene_ahead_;   // dropped beside the last generation
    std::optional<uint64_t> last_seed_;
    int threads_;
    sgg_config lane_config_;  // the config of a batch lane: 1 thread, no mesh_dir (source_ is shared)
    std::vector<std::unique_ptr<Context>> lanes_;
};

}  // namespace sgg::detail
