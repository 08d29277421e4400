// Defaults, presets and validation of sgg_config, and its one-way translation into the
// parameter structs of the stages: below the context nothing sees sgg_config (nor
// includes sgmgrasp.h). The stage structs' own defaults are the source of the defaults
// that sgg_config_init reports, where a stage struct has the field.
#pragma once

#include <string>

#include "annotate/annotate.hpp"
#include "core/camera.hpp"
#include "scene/physics.hpp"
#include "render/colour_render.hpp"
#include "render/projector.hpp"
#include "render/stereo_render.hpp"
#include "scene/scene.hpp"
#include "stereo/sgbm_opencv.hpp"
#include "stereo/sgm.hpp"
#include "sgmgrasp.h"
#include "stereo/stereo_matcher.hpp"
#include "scene/viewpoint.hpp"

namespace sgg::detail {

sgg_config default_config();
void apply_sensor_preset(sgg_config& config, int32_t sensor);
// The struct_size a caller's config may have: this library's sizeof(sgg_config) or an earlier
// version's (0.1.0's and 0.2.0's, without `colour`); throws Error(kInvalidArgument) for another.
size_t known_config_size(size_t struct_size);
// A caller's config of any known size as this library's: the fields it lacks get their defaults.
sgg_config complete_config(const sgg_config& caller);
// Writes the first struct_size bytes of `full` (a known size) into the caller's struct.
void write_config(sgg_config& caller, const sgg_config& full, size_t struct_size);
// Throws Error(kInvalidArgument) naming the first bad field and its range.
void validate_config(const sgg_config& config);

// One row of the parameter table (config.cpp) that validate_config checks first: every
// range-checked numeric field, its inclusive static bounds and its default. The rules
// that involve two fields (cx < width, min <= max, p2 > p1) or a step (odd, multiple of
// 16) are checked after the table by validate_config and the stages' validators.
struct ConfigField {
    const char* name;       // "width", "sgm.p1", "annotation.friction"
    double min, max;        // inclusive
    double default_value;   // what sgg_config_init sets
    bool integer;           // an int32_t field (else float or double)
    size_t offset, size;    // where the field lies in sgg_config: 4 bytes (int32_t, float) or 8 (double)
};
int32_t config_field_count();
const ConfigField* config_field(int32_t index);          // nullptr outside [0, count)
const ConfigField* find_config_field(const char* name);  // nullptr if unknown

Intrinsics intrinsics_of(const sgg_config& config);
PhysicsParams physics_params_of(const sgg_config& config);
SgmParams sgm_params_of(const sgg_config& config);
SgbmParams sgbm_params_of(const sgg_config& config);
AnnotateParams annotate_params_of(const sgg_config& config);
MatcherParams matcher_params_of(const sgg_config& config);
SceneParams scene_params_of(const sgg_config& config);
ViewpointParams viewpoint_params_of(const sgg_config& config);
// The settings every view of a context shares; the view fills in its own (the second
// light's position, the exposure at its height and its noise seed).
RenderSettings render_settings_of(const sgg_config& config);
Projector projector_of(const sgg_config& config);
// The colour camera's intrinsics, position and light (read only with colour.enabled).
ColourCamera colour_camera_of(const sgg_config& config);
// The families to draw from, or the meshes of mesh_dir loaded (throws on a bad file); each
// loader warning is appended to `warnings` as a line.
ObjectSource object_source_of(const sgg_config& config, std::string& warnings);

}  // namespace sgg::detail
