// The C ABI: the only place that turns C++ exceptions into status codes and
// messages. Every exported function body runs inside SGG_API_BEGIN/END.
#define SGG_BUILDING
#include "sgmgrasp.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include "annotate/annotate_fingers.hpp"
#include "config.hpp"
#include "context.hpp"
#include "core/ray_scene.hpp"
#include "core/error.hpp"
#include "scene/procedural.hpp"
#include "stereo/stereo_matcher.hpp"

using namespace sgg::detail;

static_assert(int(kInvalidArgument) == SGG_EINVAL && int(kOutOfMemory) == SGG_ENOMEM && int(kIo) == SGG_EIO &&
                  int(kBadMesh) == SGG_EMESH && int(kBadState) == SGG_ESTATE && int(kNullPointer) == SGG_ENULL &&
                  int(kUnsupported) == SGG_EUNSUPPORTED && int(kPhysics) == SGG_EPHYSICS &&
                  int(kInternal) == SGG_EINTERNAL,
              "error.hpp and sgmgrasp.h disagree on status codes");
static_assert(sizeof(Grasp) == sizeof(sgg_grasp), "Grasp must mirror sgg_grasp");
static_assert(kSupportInstance == SGG_MASK_SUPPORT && kBinInstance == SGG_MASK_BIN,
              "ray_scene.hpp and sgmgrasp.h disagree on the mask values");

struct sgg_ctx {
    Context impl;
    explicit sgg_ctx(const sgg_config& c) : impl(c) {}
};
struct sgg_sample {
    Sample impl;
};
struct sgg_matcher {
    StereoMatcher impl;
    std::string last_error;
    explicit sgg_matcher(const MatcherParams& p) : impl(p) {}
};

namespace {

thread_local std::string g_thread_error;  // constructors and config calls (no handle yet)

// Runs fn, storing any failure's message in `message`; returns the status.
template <typename Fn>
int guarded(std::string& message, Fn&& fn) {
    try {
        fn();
        message.clear();
        return SGG_OK;
    } catch (const Error& e) {
        message = e.what();
        return e.status();
    } catch (const std::bad_alloc&) {
        message = "out of memory";
        return SGG_ENOMEM;
    } catch (const std::exception& e) {
        message = std::string("internal error: ") + e.what();
        return SGG_EINTERNAL;
    } catch (...) {
        message = "internal error: unknown exception";
        return SGG_EINTERNAL;
    }
}

void require(const void* p, const char* what) {
    if (!p) throw Error(kNullPointer, std::string(what) + " is NULL");
}

const Sample& generated(const sgg_sample* s) {
    if (!s->impl.valid) throw Error(kBadState, "the sample has not been generated (call sgg_ctx_generate first)");
    return s->impl;
}

void copy_pose(const Iso3d& pose, double out[16]) {
    const Eigen::Matrix4d m = pose.matrix();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out[4 * r + c] = m(r, c);
}

void set_image(sgg_image* image, const void* data, const Intrinsics& K, int32_t format) {
    image->data = data;
    image->width = K.width;
    image->height = K.height;
    image->format = format;
    image->stride_bytes = int64_t(K.width) * (format == SGG_FORMAT_U8 ? 1 : format == SGG_FORMAT_RGB8 ? 3 : 4);
}

}  // namespace

extern "C" {

SGG_API uint32_t sgg_version_number(void) { return SGG_VERSION_NUMBER; }
SGG_API const char* sgg_version_string(void) { return SGG_VERSION_STRING; }

SGG_API const char* sgg_status_str(int status) {
    switch (status) {
        case SGG_OK: return "ok";
        case SGG_EINVAL: return "invalid argument";
        case SGG_ENOMEM: return "out of memory";
        case SGG_EIO: return "file or directory not readable";
        case SGG_EMESH: return "corrupt or degenerate mesh";
        case SGG_ESTATE: return "call out of order";
        case SGG_ENULL: return "NULL pointer";
        case SGG_EUNSUPPORTED: return "unsupported";
        case SGG_EPHYSICS: return "physics simulation failed";
        case SGG_EINTERNAL: return "internal error";
        default: return "unknown status";
    }
}

SGG_API const char* sgg_last_error(void) { return g_thread_error.c_str(); }

SGG_API int sgg_config_init_sized(sgg_config* config, size_t struct_size) {
    return guarded(g_thread_error, [&] {
        require(config, "config");
        write_config(*config, default_config(), struct_size);
    });
}

// The exported function of 0.1.0 beside the macro of the same name (the parentheses keep the
// macro from expanding). Only a binary built against 0.1.0's header calls it, with a struct of
// 0.1.0's size, which is all it writes: the ABI dump of 0.1.0 (tests/abi, `make test-abi`)
// holds that struct's layout up to `colour`.
SGG_API int(sgg_config_init)(sgg_config* config) {
    return sgg_config_init_sized(config, offsetof(sgg_config, colour));
}

SGG_API int sgg_config_set_sensor(sgg_config* config, int32_t sensor) {
    return guarded(g_thread_error, [&] {
        require(config, "config");
        sgg_config full = complete_config(*config);
        apply_sensor_preset(full, sensor);
        write_config(*config, full, config->struct_size);
    });
}

SGG_API int sgg_config_validate(const sgg_config* config) {
    return guarded(g_thread_error, [&] {
        require(config, "config");
        validate_config(complete_config(*config));
    });
}

SGG_API int32_t sgg_config_field_count(void) { return config_field_count(); }

SGG_API const char* sgg_config_field_name(int32_t index) {
    const ConfigField* f = config_field(index);
    return f ? f->name : nullptr;
}

SGG_API int sgg_config_field_bounds(const char* name, double* min, double* max, double* default_value) {
    return guarded(g_thread_error, [&] {
        require(name, "name");
        const ConfigField* f = find_config_field(name);
        if (!f) throw Error(kInvalidArgument, std::string("no range-checked config field is called '") + name + "'");
        if (min) *min = f->min;
        if (max) *max = f->max;
        if (default_value) *default_value = f->default_value;
    });
}

SGG_API int32_t sgg_family_count(void) { return kFamilyCount; }

SGG_API const char* sgg_family_name(int32_t family_id) {
    if (family_id < 0 || family_id >= kFamilyCount) return nullptr;
    return family_info(family_id).name;
}

SGG_API int32_t sgg_family_category(int32_t family_id) {
    if (family_id < 0 || family_id >= kFamilyCount) return SGG_EINVAL;
    return int32_t(family_info(family_id).category);
}

SGG_API sgg_ctx* sgg_ctx_new(const sgg_config* config, int* status) {
    sgg_ctx* ctx = nullptr;
    const int rc = guarded(g_thread_error, [&] {
        require(config, "config");
        ctx = new sgg_ctx(complete_config(*config));
    });
    if (status) *status = rc;
    return ctx;
}

SGG_API void sgg_ctx_free(sgg_ctx* ctx) { delete ctx; }

SGG_API const char* sgg_ctx_last_error(const sgg_ctx* ctx) {
    return ctx ? ctx->impl.last_error.c_str() : "ctx is NULL";
}

SGG_API const char* sgg_ctx_warnings(const sgg_ctx* ctx) { return ctx ? ctx->impl.warnings.c_str() : ""; }

SGG_API int32_t sgg_ctx_mesh_count(const sgg_ctx* ctx) { return ctx ? ctx->impl.mesh_count() : SGG_ENULL; }

SGG_API int sgg_ctx_generate(sgg_ctx* ctx, uint64_t seed, sgg_sample* sample) {
    if (!ctx) return SGG_ENULL;
    const int rc = guarded(ctx->impl.last_error, [&] {
        require(sample, "sample");
        ctx->impl.generate(seed, sample->impl);
    });
    if (sample) sample->impl.last_error = ctx->impl.last_error;
    return rc;
}

SGG_API int sgg_ctx_generate_batch(sgg_ctx* ctx, const uint64_t* seeds, uint32_t count, sgg_sample* const* samples) {
    if (!ctx) return SGG_ENULL;
    std::vector<Sample*> out;
    const int rc = guarded(ctx->impl.last_error, [&] {
        if (count == 0) return;
        require(seeds, "seeds");
        require(samples, "samples");
        for (uint32_t i = 0; i < count; ++i)  // first every sample there is, to mark them all on failure
            if (samples[i]) out.push_back(&samples[i]->impl);
        for (uint32_t i = 0; i < count; ++i) require(samples[i], ("samples[" + std::to_string(i) + "]").c_str());
        std::vector<Sample*> sorted = out;
        std::sort(sorted.begin(), sorted.end());
        if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
            throw Error(kInvalidArgument, "samples: the same sample is given twice; each seed needs its own");
        ctx->impl.generate_batch(seeds, count, out.data());
    });
    for (Sample* sample : out) {
        sample->last_error = ctx->impl.last_error;
        if (rc != SGG_OK) sample->valid = false;
    }
    return rc;
}

SGG_API sgg_sample* sgg_sample_new(void) {
    sgg_sample* s = nullptr;
    guarded(g_thread_error, [&] { s = new sgg_sample(); });
    return s;
}

SGG_API void sgg_sample_free(sgg_sample* sample) { delete sample; }

SGG_API const char* sgg_sample_last_error(const sgg_sample* sample) {
    return sample ? sample->impl.last_error.c_str() : "sample is NULL";
}

SGG_API const char* sgg_sample_warnings(const sgg_sample* sample) {
    return sample && sample->impl.valid ? sample->impl.warnings.c_str() : "";
}

SGG_API int sgg_sample_info_get(const sgg_sample* sample, sgg_sample_info* info) {
    if (!sample) return SGG_ENULL;
    return guarded(sample->impl.last_error, [&] {
        require(info, "info");
        const Sample& s = generated(sample);
        *info = sgg_sample_info{};
        info->seed = s.seed;
        info->scene_index = s.scene_index;
        info->view_index = s.view_index;
        info->width = s.intrinsics.width;
        info->height = s.intrinsics.height;
        info->fx = s.intrinsics.fx;
        info->fy = s.intrinsics.fy;
        info->cx = s.intrinsics.cx;
        info->cy = s.intrinsics.cy;
        info->baseline_m = s.intrinsics.baseline;
        copy_pose(s.world_from_camera, info->camera_pose);
        info->object_count = uint32_t(s.objects.size());
        info->grasp_count = uint32_t(s.grasps.size());
        info->physics_settled = s.physics_settled ? 1 : 0;
        info->ms_scene = s.times.scene;
        info->ms_physics = s.times.physics;
        info->ms_render = s.times.render;
        info->ms_match = s.times.match;
        info->ms_annotate = s.times.annotate;
        info->ms_total = s.times.total;
    });
}

SGG_API int sgg_sample_image(const sgg_sample* sample, int32_t kind, sgg_image* image) {
    if (!sample) return SGG_ENULL;
    return guarded(sample->impl.last_error, [&] {
        require(image, "image");
        const Sample& s = generated(sample);
        const Intrinsics& K = s.intrinsics;
        auto need = [&](const auto& v, const char* what) {
            if (v.empty() && s.view_skipped)
                throw Error(kBadState, std::string(what) +
                                           " was not computed: the view has no grasp and config.skip_views_without_grasps is 1");
            if (v.empty())
                throw Error(kBadState, std::string(what) + " was not computed (config.matcher is " +
                                           (std::string(what) == "confidence" ? "not SGG_MATCHER_SGM)" : "SGG_MATCHER_NONE)"));
            return static_cast<const void*>(v.data());
        };
        switch (kind) {
            case SGG_IMAGE_LEFT: set_image(image, need(s.images.left, "left"), K, SGG_FORMAT_U8); break;
            case SGG_IMAGE_RIGHT: set_image(image, need(s.images.right, "right"), K, SGG_FORMAT_U8); break;
            case SGG_IMAGE_DEPTH_GT: set_image(image, s.images.depth_gt.data(), K, SGG_FORMAT_F32); break;
            case SGG_IMAGE_MASK: set_image(image, s.images.mask.data(), K, SGG_FORMAT_U8); break;
            case SGG_IMAGE_DISPARITY: set_image(image, need(s.disparity, "disparity"), K, SGG_FORMAT_F32); break;
            case SGG_IMAGE_DEPTH: set_image(image, need(s.depth, "depth"), K, SGG_FORMAT_F32); break;
            case SGG_IMAGE_CONFIDENCE: set_image(image, need(s.confidence, "confidence"), K, SGG_FORMAT_F32); break;
            case SGG_IMAGE_COLOUR:
            case SGG_IMAGE_COLOUR_DEPTH_GT:
            case SGG_IMAGE_DEPTH_REGISTERED: {
                if (!s.colour_enabled)
                    throw Error(kBadState, "the colour images were not computed (config.colour.enabled is 0)");
                const Intrinsics& C = s.colour_intrinsics;
                if (kind == SGG_IMAGE_COLOUR) set_image(image, need(s.colour.rgb, "colour"), C, SGG_FORMAT_RGB8);
                else if (kind == SGG_IMAGE_COLOUR_DEPTH_GT)
                    set_image(image, need(s.colour.depth_gt, "colour_depth_gt"), C, SGG_FORMAT_F32);
                else set_image(image, need(s.depth_registered, "depth_registered"), C, SGG_FORMAT_F32);
                break;
            }
            default:
                throw Error(kInvalidArgument, "image kind = " + std::to_string(kind) + " is out of range [0, 9]");
        }
    });
}

SGG_API int sgg_sample_colour_camera(const sgg_sample* sample, int32_t* width, int32_t* height, double intrinsics[4],
                                     double position_m[3]) {
    if (!sample) return SGG_ENULL;
    return guarded(sample->impl.last_error, [&] {
        const Sample& s = generated(sample);
        if (!s.colour_enabled) throw Error(kBadState, "the sample has no colour camera (config.colour.enabled is 0)");
        const Intrinsics& C = s.colour_intrinsics;
        if (width) *width = C.width;
        if (height) *height = C.height;
        if (intrinsics) {
            intrinsics[0] = C.fx;
            intrinsics[1] = C.fy;
            intrinsics[2] = C.cx;
            intrinsics[3] = C.cy;
        }
        if (position_m)
            for (int i = 0; i < 3; ++i) position_m[i] = s.colour_position[i];
    });
}

SGG_API int sgg_sample_object(const sgg_sample* sample, uint32_t index, sgg_object_info* info) {
    if (!sample) return SGG_ENULL;
    return guarded(sample->impl.last_error, [&] {
        require(info, "info");
        const Sample& s = generated(sample);
        if (index >= s.objects.size())
            throw Error(kInvalidArgument, "object index = " + std::to_string(index) + " is out of range [0, " +
                                              std::to_string(s.objects.size()) + ")");
        const SampleObject& o = s.objects[index];
        *info = sgg_object_info{};
        info->instance = o.instance;
        info->family_id = o.family_id;
        info->source = o.from_mesh ? SGG_OBJECTS_MESH_DIR : SGG_OBJECTS_PROCEDURAL;
        for (int k = 0; k < 8; ++k) info->params[k] = o.params[size_t(k)];
        copy_pose(o.pose_world, info->pose_world);
        copy_pose(o.pose_camera, info->pose_camera);
        info->triangle_count = o.triangle_count;
        info->material_dark = o.material.dark;
        info->material_shiny = o.material.shiny;
        info->albedo = o.material.albedo;
        info->specular = o.material.specular;
        info->specular_exponent = o.material.specular_exponent;
    });
}

SGG_API int sgg_sample_grasps(const sgg_sample* sample, const sgg_grasp** grasps, uint32_t* count) {
    if (!sample) return SGG_ENULL;
    return guarded(sample->impl.last_error, [&] {
        require(grasps, "grasps");
        require(count, "count");
        const Sample& s = generated(sample);
        *grasps = reinterpret_cast<const sgg_grasp*>(s.grasps.data());
        *count = uint32_t(s.grasps.size());
    });
}

SGG_API int sgg_sample_finger_test(const sgg_sample* sample, const sgg_grasp* grasp, float depth_m,
                                   int32_t* clear, int32_t* blocker) {
    if (!sample) return SGG_ENULL;
    return guarded(sample->impl.last_error, [&] {
        require(grasp, "grasp");
        require(clear, "clear");
        const Sample& s = generated(sample);
        const Intrinsics& k = s.intrinsics;
        if (!(grasp->center_x >= 0 && grasp->center_x <= float(k.width - 1) && grasp->center_y >= 0 &&
              grasp->center_y <= float(k.height - 1)))
            throw Error(kInvalidArgument, "grasp centre (" + format_number(grasp->center_x) + ", " +
                                              format_number(grasp->center_y) + ") is outside the " +
                                              std::to_string(k.width) + " x " + std::to_string(k.height) + " image");
        if (!std::isfinite(grasp->angle))
            throw Error(kInvalidArgument, "grasp angle = " + format_number(grasp->angle) + " is not finite");
        if (!(grasp->opening > 0 && grasp->opening <= float(k.width + k.height)))
            throw Error(kInvalidArgument, "grasp opening = " + format_number(grasp->opening) +
                                              " px must lie in (0, width + height]");
        if (!(depth_m >= 0 && depth_m <= 1e3f))
            throw Error(kInvalidArgument, "depth_m = " + format_number(depth_m) +
                                              " must lie in [0, 1000] (0: the ground-truth depth at the centre)");
        validate_annotate_params(s.annotate_params);
        float depth = depth_m;
        if (depth == 0) {
            const size_t centre = size_t(std::lround(grasp->center_y)) * size_t(k.width) + size_t(std::lround(grasp->center_x));
            depth = s.images.depth_gt[centre];
            if (!(depth > 0))
                throw Error(kInvalidArgument, "depth_m = 0 but the ground truth sees nothing at the grasp centre: "
                                              "give the depth the fingers descend to");
        }
        const int32_t hit = rectangle_blocker(annotate_input(*s.view, k, s.images.mask.data()), s.annotate_params, grasp->center_x, grasp->center_y, grasp->angle,
                                              grasp->opening, depth);
        *clear = hit == kNoBlocker;
        if (blocker) *blocker = hit == kNoBlocker ? 0 : hit;
    });
}

SGG_API sgg_matcher* sgg_matcher_new(const sgg_config* config, int* status) {
    sgg_matcher* m = nullptr;
    const int rc = guarded(g_thread_error, [&] {
        require(config, "config");
        const sgg_config full = complete_config(*config);
        validate_config(full);
        if (full.matcher == SGG_MATCHER_NONE)
            throw Error(kInvalidArgument, "matcher = SGG_MATCHER_NONE: choose SGG_MATCHER_SGM or SGG_MATCHER_OPENCV_SGBM");
        m = new sgg_matcher(matcher_params_of(full));
    });
    if (status) *status = rc;
    return m;
}

SGG_API void sgg_matcher_free(sgg_matcher* matcher) { delete matcher; }

SGG_API const char* sgg_matcher_last_error(const sgg_matcher* matcher) {
    return matcher ? matcher->last_error.c_str() : "matcher is NULL";
}

SGG_API int sgg_matcher_compute(sgg_matcher* matcher, const uint8_t* left, int64_t left_stride,
                                const uint8_t* right, int64_t right_stride, int32_t width, int32_t height,
                                float* disparity, int64_t disparity_stride, float* confidence,
                                int64_t confidence_stride) {
    if (!matcher) return SGG_ENULL;
    return guarded(matcher->last_error, [&] {
        require(left, "left");
        require(right, "right");
        require(disparity, "disparity");
        check_range<int32_t>("width", width, 1, SGG_MAX_IMAGE_SIDE);
        check_range<int32_t>("height", height, 1, SGG_MAX_IMAGE_SIDE);
        check_range<int64_t>("left_stride", left_stride, width, int64_t(1) << 30);
        check_range<int64_t>("right_stride", right_stride, width, int64_t(1) << 30);
        check_range<int64_t>("disparity_stride", disparity_stride, int64_t(4) * width, int64_t(1) << 32);
        if (disparity_stride % 4 != 0)
            throw Error(kInvalidArgument, "disparity_stride = " + std::to_string(disparity_stride) + " must be a multiple of 4");
        if (confidence) {
            check_range<int64_t>("confidence_stride", confidence_stride, int64_t(4) * width, int64_t(1) << 32);
            if (confidence_stride % 4 != 0)
                throw Error(kInvalidArgument, "confidence_stride = " + std::to_string(confidence_stride) + " must be a multiple of 4");
        }
        matcher->impl.match(left, size_t(left_stride), right, size_t(right_stride), width, height, disparity,
                            size_t(disparity_stride / 4), confidence, size_t(confidence ? confidence_stride / 4 : 0));
    });
}

}  // extern "C"
