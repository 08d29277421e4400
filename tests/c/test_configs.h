/* The camera modes the C and C++ tests (and benchmarks/output_hashes.c) share, one definition
 * each. C99, so that the pure C consumer (test_api.c) includes it too. */
#ifndef SGMGRASP_TEST_CONFIGS_H
#define SGMGRASP_TEST_CONFIGS_H

#include "sgmgrasp.h"

/* rc_visard's 320 x 240 Medium depth mode (half its 640 x 480 full resolution): the cpu
 * recipe's sensor mode, fast enough for a test. */
#define SGG_TEST_MEDIUM_WIDTH 320
#define SGG_TEST_MEDIUM_HEIGHT 240
#define SGG_TEST_MEDIUM_FOCAL_PX 271.5
#define SGG_TEST_MEDIUM_CX 159.5
#define SGG_TEST_MEDIUM_CY 119.5

static inline void sgg_test_set_medium_mode(sgg_config* config) {
    config->width = SGG_TEST_MEDIUM_WIDTH;
    config->height = SGG_TEST_MEDIUM_HEIGHT;
    config->focal_px = SGG_TEST_MEDIUM_FOCAL_PX;
    config->cx = SGG_TEST_MEDIUM_CX;
    config->cy = SGG_TEST_MEDIUM_CY;
}

/* The matcher the cpu recipe runs in that mode (MEDIUM_MODE in torch_data/recipes.py; test_c_configs
 * checks that the two agree). */
#define SGG_TEST_MEDIUM_NUM_DISPARITIES 64
#define SGG_TEST_MEDIUM_SGM_PATHS 8

static inline void sgg_test_set_medium_recipe(sgg_config* config) {
    sgg_test_set_medium_mode(config);
    config->sgm.num_disparities = SGG_TEST_MEDIUM_NUM_DISPARITIES;
    config->sgm.paths = SGG_TEST_MEDIUM_SGM_PATHS;
}

/* The 160 x 120 camera of the Python tests' TINY_CONFIG (tests/python/conftest.py). */
static inline void sgg_test_set_tiny_camera(sgg_config* config) {
    config->width = 160;
    config->height = 120;
    config->focal_px = 136.0;
    config->cx = 79.5;
    config->cy = 59.5;
}

#endif /* SGMGRASP_TEST_CONFIGS_H */
