// Defaults, presets and validation of sgg_config, and its translation into the
// parameter structs of the stages. The stage structs' own defaults are the
// single source of the defaults that sgg_config_init reports.
#pragma once

#include "annotate.hpp"
#include "camera.hpp"
#include "physics.hpp"
#include "render.hpp"
#include "sgbm_opencv.hpp"
#include "sgm.hpp"
#include "sgmgrasp.h"

namespace sgg::detail {

sgg_config default_config();
void apply_sensor_preset(sgg_config& config, int32_t sensor);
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
};
int32_t config_field_count();
const ConfigField* config_field(int32_t index);          // nullptr outside [0, count)
const ConfigField* find_config_field(const char* name);  // nullptr if unknown

Intrinsics intrinsics_of(const sgg_config& config);
PhysicsParams physics_params_of(const sgg_config& config);
SgmParams sgm_params_of(const sgg_config& config);
SgbmParams sgbm_params_of(const sgg_config& config);
AnnotateParams annotate_params_of(const sgg_config& config);

}  // namespace sgg::detail
