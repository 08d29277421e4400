#include "config.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <iterator>
#include <string>
#include <type_traits>
#include <vector>

#include "core/error.hpp"
#include "core/isa.hpp"
#include "scene/mesh_io.hpp"
#include "scene/procedural.hpp"

namespace sgg::detail {

namespace {

// The fields that each C parameter struct shares, by name, with its stage's struct: one
// list for the copies both ways (flags convert between int32_t 0/1 and bool).
#define SGG_SGM_SHARED_FIELDS(X)                                                           \
    X(min_disparity) X(num_disparities) X(census_width) X(census_height) X(bt_weight)      \
    X(paths) X(p1) X(p2) X(p2_adaptive) X(uniqueness_ratio) X(lr_check) X(lr_max_diff)    \
    X(segment_min_size) X(segment_max_diff) X(median3) X(subpixel) X(match_left_strip)
#define SGG_SGBM_SHARED_FIELDS(X)                                                          \
    X(mode) X(min_disparity) X(num_disparities) X(block_size) X(p1) X(p2)                 \
    X(disp12_max_diff) X(pre_filter_cap) X(uniqueness_ratio) X(speckle_window_size)       \
    X(speckle_range)
#define SGG_ANNOTATE_SHARED_FIELDS(X)                                                      \
    X(candidates_per_object) X(friction) X(normal_tolerance_deg) X(line_tolerance_deg)    \
    X(gripper_max_opening) X(finger_width) X(finger_thickness) X(opening_margin)          \
    X(jaw_fraction) X(tiles_x) X(tiles_y) X(weight_distance) X(weight_antipodality)       \
    X(max_grasps) X(min_opening)
#define SGG_COPY_TO(field) to.field = from.field;

// The sections whose sgg_config fields are named otherwise than their stage's fields:
// X(config field, stage field). default_config copies the stage's defaults through the same
// list that *_params_of copies the config back with (flags: int32_t 0/1 <-> bool).
#define SGG_SCENE_FIELDS(X)                                                                \
    X(min_objects, min_objects) X(max_objects, max_objects) X(use_bin, use_bin)           \
    X(bin_inner_x, bin_inner_x) X(bin_inner_y, bin_inner_y) X(bin_inner_z, bin_inner_z)   \
    X(bin_wall, bin_wall) X(support_albedo_min, support_albedo_min)                       \
    X(support_albedo_max, support_albedo_max) X(drop_height_min, drop_height_min)         \
    X(drop_height_max, drop_height_max) X(dark_probability, dark_probability)             \
    X(shiny_probability, shiny_probability)
#define SGG_PHYSICS_FIELDS(X)                                                              \
    X(physics_step_s, step_s) X(physics_time_limit_s, time_limit_s)                       \
    X(rest_linear_velocity, rest_linear_velocity) X(rest_angular_velocity, rest_angular_velocity)
#define SGG_VIEWPOINT_FIELDS(X)                                                            \
    X(camera_distance_min, camera_distance_min) X(camera_distance_max, camera_distance_max) \
    X(camera_tilt_max_deg, camera_tilt_max_deg) X(camera_tilt_max_bin_deg, camera_tilt_max_bin_deg) \
    X(camera_aim_jitter_m, camera_aim_jitter_m)
#define SGG_PROJECTOR_FIELDS(X)                                                            \
    X(projector_power, power) X(projector_fill, fill) X(projector_dot_px, dot_px)         \
    X(projector_pattern_seed, pattern_seed)
#define SGG_RENDER_FIELDS(X)                                                               \
    X(ambient, ambient) X(second_light, second_light) X(second_light_power, second_light_power) \
    X(exposure, exposure) X(gain, gain) X(shot_noise, shot_noise) X(read_noise, read_noise) \
    X(supersampling, supersampling)

// A value converted to the type of the field it is copied into: a flag to bool or to 0/1.
template <typename To, typename From>
To field_value(From v) {
    if constexpr (std::is_same_v<To, bool>) return v != 0;
    else return To(v);
}
#define SGG_DEFAULT_OF(config_field, stage_field) \
    c.config_field = field_value<std::remove_reference_t<decltype(c.config_field)>>(stage.stage_field);
#define SGG_CONFIG_TO(config_field, stage_field) \
    p.stage_field = field_value<std::remove_reference_t<decltype(p.stage_field)>>(c.config_field);

sgg_sgm_params to_c(const SgmParams& from) {
    sgg_sgm_params to{};
    SGG_SGM_SHARED_FIELDS(SGG_COPY_TO)
    return to;
}

sgg_sgbm_params to_c(const SgbmParams& from) {
    sgg_sgbm_params to{};
    SGG_SGBM_SHARED_FIELDS(SGG_COPY_TO)
    return to;
}

sgg_annotate_params to_c(const AnnotateParams& from) {
    sgg_annotate_params to{};
    SGG_ANNOTATE_SHARED_FIELDS(SGG_COPY_TO)
    return to;
}

// Whether the config draws objects from mesh_dir (so its files are loaded).
bool uses_meshes(const sgg_config& c) {
    return c.object_source == SGG_OBJECTS_MESH_DIR || (c.object_source == SGG_OBJECTS_MIXED && c.source_weight_meshes > 0);
}

// mesh_dir's folders: one, or several separated by ':'.
std::vector<std::string> mesh_folders(const char* mesh_dir) {
    std::vector<std::string> folders;
    std::string rest = mesh_dir;
    for (size_t colon; (colon = rest.find(':')) != std::string::npos; rest.erase(0, colon + 1))
        folders.push_back(rest.substr(0, colon));
    folders.push_back(rest);
    return folders;
}

void check_min_max(const char* min_field, double lo, const char* max_field, double hi) {
    if (!(lo <= hi))
        throw Error(kInvalidArgument, std::string(min_field) + " = " + std::to_string(lo) +
                                          " must not exceed " + max_field + " = " + std::to_string(hi));
}

}  // namespace

namespace {

// One stereo head: its image, focal length, baseline and projector position; the RealSense
// ones also their emitter's dots and the device's matcher. Values and sources: docs/sensor.md
// ("Presets").
struct SensorPreset {
    int32_t width, height;
    double focal_px, baseline_m, projector_offset_m;
    double projector_dot_px;  // 0: the library's default stays
    bool device_matcher;      // census 7 x 7, 128 disparities, left-right check (SAPIEN's model)
    // The colour camera: width 0 is the left camera itself; else its image, focal length and
    // its centre's x in the left camera frame.
    int32_t colour_width, colour_height;
    double colour_focal_px, colour_offset_x_m;
};

// Indexed by enum sgg_sensor.
constexpr SensorPreset kSensorPresets[] = {
    // rc_visard 65 and 160: horizontal FOV 61 deg (f = 320 / tan(30.5 deg)); the projector
    // midway; the colour models' left camera gives the colour image.
    {640, 480, 543.0, 0.065, 0.0325, 0.0, false, 0, 0, 0.0, 0.0},
    {640, 480, 543.0, 0.16, 0.08, 0.0, false, 0, 0, 0.0, 0.0},
    // D415: 65 x 39 deg (f = 640 / tan(32.5 deg)); the emitter midway (an estimate). Its RGB
    // sensor: 1920 x 1080, 69 x 42 deg (f = 960 / tan(34.5 deg)), 15 mm from the left imager on
    // the side away from the right one (x = -15 mm, as the devices' calibrations report).
    {1280, 720, 1005.0, 0.055, 0.0275, 3.0, true, 1920, 1080, 1396.8, -0.015},
    // D435 in its default mode: SAPIEN's focal length (89 x 58 deg); the emitter 29 mm right of
    // the left imager; its RGB sensor as the D415's.
    {848, 480, 430.14, 0.050, 0.029, 2.0, true, 1920, 1080, 1396.8, -0.015},
};
static_assert(std::size(kSensorPresets) == SGG_SENSOR_REALSENSE_D435 + 1, "one preset per enum sgg_sensor value");

}  // namespace

void apply_sensor_preset(sgg_config& c, int32_t sensor) {
    check_range<int32_t>("sensor", sensor, SGG_SENSOR_RC_VISARD65, SGG_SENSOR_REALSENSE_D435);
    const SensorPreset& p = kSensorPresets[sensor];
    c.width = p.width;
    c.height = p.height;
    c.focal_px = p.focal_px;
    c.cx = 0.5 * double(p.width) - 0.5;
    c.cy = 0.5 * double(p.height) - 0.5;
    c.baseline_m = p.baseline_m;
    c.projector_offset_m = p.projector_offset_m;
    if (p.projector_dot_px > 0) c.projector_dot_px = p.projector_dot_px;
    if (p.device_matcher) {
        c.sgm.census_width = 7;
        c.sgm.census_height = 7;
        c.sgm.num_disparities = 128;
        c.sgm.lr_check = 1;
    }
    sgg_colour_params& colour = c.colour;
    const bool own_image = p.colour_width > 0;
    colour.width = p.colour_width;
    colour.height = p.colour_height;
    colour.focal_px = own_image ? p.colour_focal_px : c.focal_px;
    colour.cx = own_image ? 0.5 * double(p.colour_width) - 0.5 : c.cx;
    colour.cy = own_image ? 0.5 * double(p.colour_height) - 0.5 : c.cy;
    colour.offset_x_m = p.colour_offset_x_m;
    colour.offset_y_m = colour.offset_z_m = 0.0;
}

// The size of sgg_config in 0.1.0 and 0.2.0: everything before `colour`.
constexpr size_t kConfigSizeBeforeColour = offsetof(sgg_config, colour);

size_t known_config_size(size_t struct_size) {
    if (struct_size == sizeof(sgg_config) || struct_size == kConfigSizeBeforeColour) return struct_size;
    throw Error(kInvalidArgument, "struct_size = " + std::to_string(struct_size) + " is neither this library's sizeof(sgg_config) = " +
                                      std::to_string(sizeof(sgg_config)) + " nor 0.1.0's and 0.2.0's " +
                                      std::to_string(kConfigSizeBeforeColour) +
                                      ": the caller was built against a later sgmgrasp.h (rebuild it), or did not call sgg_config_init()");
}

sgg_config complete_config(const sgg_config& caller) {
    const size_t size = known_config_size(caller.struct_size);
    sgg_config c = default_config();
    std::memcpy(static_cast<void*>(&c), &caller, size);
    c.struct_size = sizeof(sgg_config);
    return c;
}

void write_config(sgg_config& caller, const sgg_config& full, size_t struct_size) {
    const size_t size = known_config_size(struct_size);
    std::memcpy(static_cast<void*>(&caller), &full, size);
    caller.struct_size = size;
}

sgg_config default_config() {
    sgg_config c{};
    c.struct_size = sizeof(sgg_config);
    apply_sensor_preset(c, SGG_SENSOR_RC_VISARD65);
    c.object_source = SGG_OBJECTS_PROCEDURAL;
    c.family_mask = (uint64_t(1) << kShapeFamilyCount) - 1;
    const ObjectSource source;
    c.procedural_detail = source.detail;
    c.source_weight_families = source.weight_families;
    c.source_weight_random = source.weight_random;
    c.source_weight_meshes = source.weight_meshes;
    c.mesh_dir = nullptr;
    c.mesh_scale = 1.0;
    c.mesh_normalize_size = 0.0;
    c.views_per_scene = 1;
    {
        const SceneParams stage;
        SGG_SCENE_FIELDS(SGG_DEFAULT_OF)
    }
    {
        const PhysicsParams stage;
        SGG_PHYSICS_FIELDS(SGG_DEFAULT_OF)
    }
    {
        const ViewpointParams stage;
        SGG_VIEWPOINT_FIELDS(SGG_DEFAULT_OF)
    }
    {
        const ProjectorParams stage;
        SGG_PROJECTOR_FIELDS(SGG_DEFAULT_OF)
    }
    {
        const RenderSettings stage;
        SGG_RENDER_FIELDS(SGG_DEFAULT_OF)
    }
    c.threads = 1;
    c.matcher = SGG_MATCHER_SGM;
    c.sgm = to_c(SgmParams{});
    c.sgbm = to_c(SgbmParams{});
    c.annotate = 1;
    c.annotation = to_c(AnnotateParams{});
    c.skip_views_without_grasps = 0;
    {
        const ColourCamera stage;
        c.colour.enabled = 0;
        c.colour.ambient = stage.ambient;
        c.colour.room_light_power = stage.room_light_power;
        c.colour.exposure = stage.exposure;
    }
    return c;
}


namespace {

// ---- the parameter table: the one source of the range of every numeric field ----
// X(field, lo, hi, group): `field` is the member path in sgg_config (its name in
// messages and in sgg_config_field_*), [lo, hi] its inclusive bounds in the field's own
// type (so a float's bound is the float nearest to it), `group` when it is checked: every
// field of a stage is checked only when the stage runs, as before (a config with
// matcher = SGG_MATCHER_NONE and an unused sgm.p1 = 0 stays valid). The header's range
// comments are checked against this table by tests/python/test_config_table.py.
#define SGG_CONFIG_FIELDS(X)                                       \
    X(width, 16, SGG_MAX_IMAGE_SIDE, kAlways)                       \
    X(height, 16, SGG_MAX_IMAGE_SIDE, kAlways)                      \
    X(focal_px, 1.0, 100000.0, kAlways)                             \
    X(cx, 0.0, SGG_MAX_IMAGE_SIDE - 1, kAlways)                     \
    X(cy, 0.0, SGG_MAX_IMAGE_SIDE - 1, kAlways)                     \
    X(baseline_m, 0.001, 2.0, kAlways)                              \
    X(min_objects, 1, SGG_MAX_OBJECTS, kAlways)                     \
    X(max_objects, 1, SGG_MAX_OBJECTS, kAlways)                     \
    X(object_source, SGG_OBJECTS_PROCEDURAL, SGG_OBJECTS_MIXED, kAlways) \
    X(procedural_detail, kMinDetail, kMaxDetail, kAlways)           \
    X(source_weight_families, 0.0, 1e6, kAlways)                    \
    X(source_weight_random, 0.0, 1e6, kAlways)                      \
    X(source_weight_meshes, 0.0, 1e6, kAlways)                      \
    X(mesh_scale, 1e-6, 1000.0, kAlways)                            \
    X(mesh_normalize_size, 0.0, 1.0, kAlways)                       \
    X(use_bin, 0, 1, kAlways)                                       \
    X(bin_inner_x, 0.1, 2.0, kAlways)                               \
    X(bin_inner_y, 0.1, 2.0, kAlways)                               \
    X(bin_inner_z, 0.02, 2.0, kAlways)                              \
    X(bin_wall, 0.002, 0.1, kAlways)                                \
    X(views_per_scene, 1, 1024, kAlways)                            \
    X(support_albedo_min, 0.0, 1.0, kAlways)                        \
    X(support_albedo_max, 0.0, 1.0, kAlways)                        \
    X(drop_height_min, 0.0, 1.0, kAlways)                           \
    X(drop_height_max, 0.0, 1.0, kAlways)                           \
    X(physics_step_s, 1e-4, 0.02, kAlways)                          \
    X(physics_time_limit_s, 0.01, 30.0, kAlways)                    \
    X(rest_linear_velocity, 1e-5, 1.0, kAlways)                     \
    X(rest_angular_velocity, 1e-5, 10.0, kAlways)                   \
    X(camera_distance_min, 0.1, 3.0, kAlways)                       \
    X(camera_distance_max, 0.1, 3.0, kAlways)                       \
    X(camera_tilt_max_deg, 0.0, 80.0, kAlways)                      \
    X(camera_tilt_max_bin_deg, 0.0, 80.0, kAlways)                  \
    X(camera_aim_jitter_m, 0.0, 0.5, kAlways)                       \
    X(projector_power, 0.0, 100.0, kAlways)                         \
    X(projector_fill, 0.05, 0.95, kAlways)                          \
    X(projector_dot_px, 0.5, 16.0, kAlways)                         \
    X(projector_offset_m, -2.0, 2.0, kAlways)                       \
    X(ambient, 0.0, 10.0, kAlways)                                  \
    X(second_light, 0, 1, kAlways)                                  \
    X(second_light_power, 0.0, 100.0, kAlways)                      \
    X(dark_probability, 0.0, 1.0, kAlways)                          \
    X(shiny_probability, 0.0, 1.0, kAlways)                         \
    X(exposure, 0.01, 100.0, kAlways)                               \
    X(gain, 0.1, 16.0, kAlways)                                     \
    X(shot_noise, 0.0, 10.0, kAlways)                               \
    X(read_noise, 0.0, 50.0, kAlways)                               \
    X(supersampling, 1, 4, kAlways)                                 \
    X(threads, 1, SGG_MAX_THREADS, kAlways)                         \
    X(matcher, SGG_MATCHER_NONE, SGG_MATCHER_OPENCV_SGBM, kAlways)  \
    X(annotate, 0, 1, kAlways)                                      \
    X(skip_views_without_grasps, 0, 1, kAlways)                     \
    X(sgm.p2_adaptive, 0, 1, kSgm)                                  \
    X(sgm.lr_check, 0, 1, kSgm)                                     \
    X(sgm.median3, 0, 1, kSgm)                                      \
    X(sgm.subpixel, 0, 1, kSgm)                                     \
    X(sgm.match_left_strip, 0, 1, kSgm)                             \
    X(colour.enabled, 0, 1, kAlways)                                \
    X(colour.width, 0, SGG_MAX_IMAGE_SIDE, kColour)                 \
    X(colour.height, 0, SGG_MAX_IMAGE_SIDE, kColour)                \
    X(colour.focal_px, 1.0, 100000.0, kColourImage)                 \
    X(colour.cx, 0.0, SGG_MAX_IMAGE_SIDE - 1, kColourImage)         \
    X(colour.cy, 0.0, SGG_MAX_IMAGE_SIDE - 1, kColourImage)         \
    X(colour.offset_x_m, -1.0, 1.0, kColourImage)                      \
    X(colour.offset_y_m, -1.0, 1.0, kColourImage)                      \
    X(colour.offset_z_m, -1.0, 1.0, kColourImage)                      \
    X(colour.ambient, 0.0, 10.0, kColour)                           \
    X(colour.room_light_power, 0.0, 100.0, kColour)                 \
    X(colour.exposure, 0.01, 100.0, kColour)
// ... then the stages' interval fields, from their own bounds lists (SGG_SGM_BOUNDS in
// sgm.hpp, SGG_SGBM_BOUNDS in sgbm_opencv.hpp, SGG_ANNOTATE_BOUNDS in annotate.hpp), which
// their validators expand too: each range is written once.

// kColour: with the colour camera on; kColourImage: with it on and an image of its own
// (colour.width > 0; with 0 it is the left camera's).
enum FieldGroup { kAlways, kSgm, kSgbm, kAnnotate, kColour, kColourImage };

bool group_active(const sgg_config& c, FieldGroup g) {
    switch (g) {
        case kAlways: return true;
        case kSgm: return c.matcher == SGG_MATCHER_SGM;
        case kSgbm: return c.matcher == SGG_MATCHER_OPENCV_SGBM;
        case kAnnotate: return c.annotate != 0;
        case kColour: return c.colour.enabled != 0;
        case kColourImage: return c.colour.enabled != 0 && c.colour.width != 0;
    }
    return true;
}

template <typename T>
using FieldType = std::remove_cv_t<std::remove_reference_t<T>>;

void check_table(const sgg_config& c) {
#define SGG_CHECK_FIELD(field, lo, hi, group)                                       \
    if (group_active(c, group)) {                                                   \
        using T = FieldType<decltype(c.field)>;                                     \
        check_range<T>(#field, c.field, T(lo), T(hi));                              \
    }
    SGG_CONFIG_FIELDS(SGG_CHECK_FIELD)
#define SGG_CHECK_SGM(field, lo, hi) SGG_CHECK_FIELD(sgm.field, lo, hi, kSgm)
#define SGG_CHECK_SGBM(field, lo, hi) SGG_CHECK_FIELD(sgbm.field, lo, hi, kSgbm)
#define SGG_CHECK_ANNOTATION(field, lo, hi) SGG_CHECK_FIELD(annotation.field, lo, hi, kAnnotate)
    SGG_SGM_BOUNDS(SGG_CHECK_SGM)
    SGG_SGBM_BOUNDS(SGG_CHECK_SGBM)
    SGG_ANNOTATE_BOUNDS(SGG_CHECK_ANNOTATION)
#undef SGG_CHECK_SGM
#undef SGG_CHECK_SGBM
#undef SGG_CHECK_ANNOTATION
#undef SGG_CHECK_FIELD
}

std::vector<ConfigField> build_table() {
    const sgg_config d = default_config();
    std::vector<ConfigField> rows;
#define SGG_ROW_FIELD(field, lo, hi, group)                                         \
    {                                                                               \
        using T = FieldType<decltype(d.field)>;                                     \
        rows.push_back(ConfigField{#field, double(T(lo)), double(T(hi)), double(d.field), \
                                   std::is_integral_v<T>, offsetof(sgg_config, field), sizeof(T)}); \
    }
    SGG_CONFIG_FIELDS(SGG_ROW_FIELD)
#define SGG_ROW_SGM(field, lo, hi) SGG_ROW_FIELD(sgm.field, lo, hi, kSgm)
#define SGG_ROW_SGBM(field, lo, hi) SGG_ROW_FIELD(sgbm.field, lo, hi, kSgbm)
#define SGG_ROW_ANNOTATION(field, lo, hi) SGG_ROW_FIELD(annotation.field, lo, hi, kAnnotate)
    SGG_SGM_BOUNDS(SGG_ROW_SGM)
    SGG_SGBM_BOUNDS(SGG_ROW_SGBM)
    SGG_ANNOTATE_BOUNDS(SGG_ROW_ANNOTATION)
#undef SGG_ROW_SGM
#undef SGG_ROW_SGBM
#undef SGG_ROW_ANNOTATION
#undef SGG_ROW_FIELD
    return rows;
}

const std::vector<ConfigField>& table() {
    static const std::vector<ConfigField> rows = build_table();  // immutable once built
    return rows;
}

}  // namespace

int32_t config_field_count() { return int32_t(table().size()); }

const ConfigField* config_field(int32_t index) {
    return index >= 0 && index < config_field_count() ? &table()[size_t(index)] : nullptr;
}

const ConfigField* find_config_field(const char* name) {
    if (!name) return nullptr;
    for (const ConfigField& f : table())
        if (std::strcmp(f.name, name) == 0) return &f;
    return nullptr;
}

void validate_config(const sgg_config& c) {
    if (c.struct_size != sizeof(sgg_config))
        throw Error(kInvalidArgument, "struct_size = " + std::to_string(c.struct_size) + " but sizeof(sgg_config) = " +
                                          std::to_string(sizeof(sgg_config)) +
                                          " in this library: call sgg_config_init() first, or complete_config()");
    check_table(c);  // every static range; what follows needs two fields or more than a range
    check_range<int64_t>("width*height", int64_t(c.width) * c.height, 256, SGG_MAX_IMAGE_PIXELS);
    check_range("cx", c.cx, 0.0, double(c.width - 1));
    check_range("cy", c.cy, 0.0, double(c.height - 1));
    check_min_max("min_objects", c.min_objects, "max_objects", c.max_objects);
    const uint64_t all_families = (uint64_t(1) << kFamilyCount) - 1;  // the random family included
    if (c.family_mask == 0 || (c.family_mask & ~all_families) != 0)
        throw Error(kInvalidArgument, "family_mask = " + std::to_string(c.family_mask) +
                                          " must be a nonzero bitmask over families 0.." +
                                          std::to_string(kFamilyCount - 1));
    if (c.object_source == SGG_OBJECTS_MIXED &&
        !(c.source_weight_families + c.source_weight_random + c.source_weight_meshes > 0))
        throw Error(kInvalidArgument, "source_weight_families, source_weight_random and source_weight_meshes are all 0: "
                                      "with object_source SGG_OBJECTS_MIXED at least one must be positive");
    if (uses_meshes(c) && (!c.mesh_dir || !*c.mesh_dir))
        throw Error(kInvalidArgument, c.object_source == SGG_OBJECTS_MESH_DIR
                                          ? "mesh_dir must name a directory when object_source is SGG_OBJECTS_MESH_DIR"
                                          : "mesh_dir must name a directory when object_source is SGG_OBJECTS_MIXED "
                                            "and source_weight_meshes > 0");
    check_min_max("support_albedo_min", c.support_albedo_min, "support_albedo_max", c.support_albedo_max);
    check_min_max("drop_height_min", c.drop_height_min, "drop_height_max", c.drop_height_max);
    check_min_max("camera_distance_min", c.camera_distance_min, "camera_distance_max", c.camera_distance_max);
    if (c.matcher == SGG_MATCHER_SGM) validate_sgm_params(sgm_params_of(c), c.width, c.height);
    if (c.matcher == SGG_MATCHER_OPENCV_SGBM) validate_sgbm_params(sgbm_params_of(c), c.width, c.height);
    if (c.annotate) validate_annotate_params(annotate_params_of(c));
    if (c.skip_views_without_grasps && !c.annotate)
        throw Error(kInvalidArgument, "skip_views_without_grasps = 1 needs annotate = 1 (the grasps decide which views are skipped)");
    if (c.colour.enabled && c.colour.width != 0) {
        check_range<int32_t>("colour.width", c.colour.width, 16, SGG_MAX_IMAGE_SIDE);
        check_range<int32_t>("colour.height", c.colour.height, 16, SGG_MAX_IMAGE_SIDE);
        check_range<int64_t>("colour.width*colour.height", int64_t(c.colour.width) * c.colour.height, 256,
                             SGG_MAX_IMAGE_PIXELS);
        check_range("colour.cx", c.colour.cx, 0.0, double(c.colour.width - 1));
        check_range("colour.cy", c.colour.cy, 0.0, double(c.colour.height - 1));
    } else if (c.colour.enabled && c.colour.height != 0) {
        throw Error(kInvalidArgument, "colour.width = 0 (the left camera's image) needs colour.height = 0, not " +
                                          std::to_string(c.colour.height));
    }
}

Intrinsics intrinsics_of(const sgg_config& c) {
    Intrinsics k;
    k.width = c.width;
    k.height = c.height;
    k.fx = k.fy = c.focal_px;
    k.cx = c.cx;
    k.cy = c.cy;
    k.baseline = c.baseline_m;
    return k;
}

PhysicsParams physics_params_of(const sgg_config& c) {
    PhysicsParams p;
    SGG_PHYSICS_FIELDS(SGG_CONFIG_TO)
    return p;
}

SgmParams sgm_params_of(const sgg_config& c) {
    const sgg_sgm_params& from = c.sgm;
    SgmParams to;
    SGG_SGM_SHARED_FIELDS(SGG_COPY_TO)
    to.threads = c.threads;
    return to;
}

SgbmParams sgbm_params_of(const sgg_config& c) {
    const sgg_sgbm_params& from = c.sgbm;
    SgbmParams to;
    SGG_SGBM_SHARED_FIELDS(SGG_COPY_TO)
    to.threads = c.threads;
    return to;
}

AnnotateParams annotate_params_of(const sgg_config& c) {
    const sgg_annotate_params& from = c.annotation;
    AnnotateParams to;
    SGG_ANNOTATE_SHARED_FIELDS(SGG_COPY_TO)
    return to;
}

MatcherParams matcher_params_of(const sgg_config& c) {
    MatcherParams p;
    p.kind = c.matcher == SGG_MATCHER_SGM           ? MatcherKind::kSgm
             : c.matcher == SGG_MATCHER_OPENCV_SGBM ? MatcherKind::kOpenCvSgbm
                                                    : MatcherKind::kNone;
    p.sgm = sgm_params_of(c);
    p.sgbm = sgbm_params_of(c);
    return p;
}

SceneParams scene_params_of(const sgg_config& c) {
    SceneParams p;
    SGG_SCENE_FIELDS(SGG_CONFIG_TO)
    return p;
}

ViewpointParams viewpoint_params_of(const sgg_config& c) {
    ViewpointParams p;
    SGG_VIEWPOINT_FIELDS(SGG_CONFIG_TO)
    return p;
}

RenderSettings render_settings_of(const sgg_config& c) {
    RenderSettings p;
    p.intrinsics = intrinsics_of(c);
    SGG_RENDER_FIELDS(SGG_CONFIG_TO)
    p.threads = c.threads;
    p.shade_isa = shade_isa_for(isa_choice().embree);
    return p;
}

ColourCamera colour_camera_of(const sgg_config& c) {
    ColourCamera camera;
    const sgg_colour_params& p = c.colour;
    camera.intrinsics = intrinsics_of(c);
    if (p.width != 0) {
        camera.intrinsics.width = p.width;
        camera.intrinsics.height = p.height;
        camera.intrinsics.fx = camera.intrinsics.fy = p.focal_px;
        camera.intrinsics.cx = p.cx;
        camera.intrinsics.cy = p.cy;
        camera.position = Vec3d(p.offset_x_m, p.offset_y_m, p.offset_z_m);
    }
    camera.ambient = p.ambient;
    camera.room_light_power = p.room_light_power;
    camera.exposure = p.exposure;
    return camera;
}

Projector projector_of(const sgg_config& c) {
    return Projector(c.projector_pattern_seed, c.projector_fill, c.projector_dot_px,
                     Vec3d(c.projector_offset_m, 0, 0), c.focal_px, c.width, c.height, c.projector_power);
}

ObjectSource object_source_of(const sgg_config& c, std::string& warnings) {
    using Kind = ObjectSource::Kind;
    ObjectSource source;
    source.kind = c.object_source == SGG_OBJECTS_MESH_DIR ? Kind::kMeshes
                  : c.object_source == SGG_OBJECTS_MIXED  ? Kind::kMixed
                                                          : Kind::kFamilies;
    source.detail = c.procedural_detail;
    source.weight_families = c.source_weight_families;
    source.weight_random = c.source_weight_random;
    source.weight_meshes = c.source_weight_meshes;
    for (int32_t f = 0; f < kFamilyCount; ++f)
        if (c.family_mask & (uint64_t(1) << f)) source.families.push_back(f);
    if (!uses_meshes(c)) return source;
    for (const auto& folder : mesh_folders(c.mesh_dir))
        for (const auto& file : list_mesh_files(folder)) {
            std::vector<std::string> file_warnings;
            source.meshes.push_back(std::make_shared<const Mesh>(
                load_mesh_file(file, c.mesh_scale, c.mesh_normalize_size, &file_warnings)));
            for (const auto& w : file_warnings) warnings += w + "\n";
        }
    return source;
}

}  // namespace sgg::detail
