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

Intrinsics intrinsics_of(const sgg_config& config);
PhysicsParams physics_params_of(const sgg_config& config);
SgmParams sgm_params_of(const sgg_config& config);
SgbmParams sgbm_params_of(const sgg_config& config);
AnnotateParams annotate_params_of(const sgg_config& config);

}  // namespace sgg::detail
