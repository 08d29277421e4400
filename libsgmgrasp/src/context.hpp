// The generation pipeline behind sgg_ctx: scene -> drop -> viewpoint -> stereo
// render -> matching -> annotation, filling one Sample. The context owns what
// lives across samples: the validated config, loaded meshes, the Embree
// device, the projector pattern, the matcher's buffers and the last dropped
// scene (reused by the other views of the same scene).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "annotate.hpp"
#include "camera.hpp"
#include "embree_scene.hpp"
#include "projector.hpp"
#include "render.hpp"
#include "scene.hpp"
#include "sgm.hpp"
#include "sgmgrasp.h"

namespace sgg::detail {

struct SampleObject {
    int32_t instance = 0;
    int32_t family_id = 0;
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
    std::vector<SampleObject> objects;
    std::vector<Grasp> grasps;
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
    int32_t mesh_count() const { return int32_t(source_.meshes.size()); }
    const sgg_config& config() const { return config_; }
    std::string last_error;
    std::string warnings;  // one per line, from loading the meshes

private:
    const Scene& scene_for(uint64_t scene_index, double& physics_ms, double& scene_ms);

    sgg_config config_;
    std::string mesh_dir_;  // owned copy of config.mesh_dir
    ObjectSource source_;
    EmbreeDevice device_;
    Projector projector_;
    std::unique_ptr<SgmMatcher> matcher_;
    std::optional<uint64_t> cached_scene_index_;
    Scene cached_scene_;
    std::string cached_scene_warnings_;  // physics messages of the cached scene's drop
};

}  // namespace sgg::detail
