/* A pure C consumer of libsgmgrasp, linked through pkg-config: exercises the
 * ABI end to end, its error paths and free(NULL). */
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sgmgrasp.h"
#include "test_configs.h"

static int failures = 0;
static int passes = 0;
#define CHECK(cond)                                                          \
    do {                                                                     \
        if (cond) {                                                          \
            ++passes;                                                        \
        } else {                                                             \
            ++failures;                                                      \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                    \
    } while (0)

static void test_version_and_status(void) {
    CHECK(sgg_version_number() == SGG_VERSION_NUMBER);
    CHECK(strcmp(sgg_version_string(), SGG_VERSION_STRING) == 0);
    CHECK(strcmp(sgg_status_str(SGG_OK), "ok") == 0);
    CHECK(strlen(sgg_status_str(SGG_EINVAL)) > 0);
    CHECK(strcmp(sgg_status_str(12345), "unknown status") == 0);
}

static void test_free_null_and_null_handles(void) {
    sgg_image image;
    sgg_ctx_free(NULL);
    sgg_sample_free(NULL);
    sgg_matcher_free(NULL);
    CHECK(sgg_ctx_generate(NULL, 1, NULL) == SGG_ENULL);
    CHECK(sgg_sample_image(NULL, SGG_IMAGE_LEFT, &image) == SGG_ENULL);
    CHECK(sgg_config_init(NULL) == SGG_ENULL);
    CHECK(strstr(sgg_last_error(), "NULL") != NULL);
}

/* A caller built against another version's header passes another sizeof: nothing is written
 * (not one byte past its struct, nor inside it) and the message says why. */
static void test_config_init_of_another_size(void) {
    union {
        sgg_config config;
        unsigned char bytes[sizeof(sgg_config) + 64];
    } buffer;
    size_t i, untouched = 0;
    size_t sizes[2];
    int k;
    sizes[0] = sizeof(sgg_config) - sizeof(int32_t);
    sizes[1] = sizeof(sgg_config) + 64;
    for (k = 0; k < 2; ++k) {
        memset(buffer.bytes, 0xA5, sizeof buffer.bytes);
        CHECK(sgg_config_init_sized(&buffer.config, sizes[k]) == SGG_EINVAL);
        CHECK(strstr(sgg_last_error(), "struct_size") != NULL && strstr(sgg_last_error(), "rebuild") != NULL);
        for (i = 0, untouched = 0; i < sizeof buffer.bytes; ++i) untouched += buffer.bytes[i] == 0xA5;
        CHECK(untouched == sizeof buffer.bytes);
    }
}

static void test_config_errors(void) {
    sgg_config config;
    int status = 0;
    sgg_ctx* ctx;
    CHECK(sgg_config_init(&config) == SGG_OK);
    CHECK(config.struct_size == sizeof(sgg_config));
    CHECK(config.width == 640 && config.height == 480);
    CHECK(fabs(config.baseline_m - 0.065) < 1e-12);
    CHECK(sgg_config_set_sensor(&config, SGG_SENSOR_RC_VISARD160) == SGG_OK);
    CHECK(fabs(config.baseline_m - 0.16) < 1e-12);
    CHECK(sgg_config_set_sensor(&config, SGG_SENSOR_REALSENSE_D435) == SGG_OK);
    CHECK(config.width == 848 && config.height == 480 && fabs(config.baseline_m - 0.050) < 1e-12);
    CHECK(config.sgm.census_width == 7 && config.sgm.census_height == 7 && config.sgm.num_disparities == 128);
    CHECK(sgg_config_validate(&config) == SGG_OK);
    CHECK(sgg_config_set_sensor(&config, SGG_SENSOR_REALSENSE_D415) == SGG_OK);
    CHECK(config.width == 1280 && config.height == 720 && fabs(config.baseline_m - 0.055) < 1e-12);
    CHECK(sgg_config_validate(&config) == SGG_OK);
    CHECK(sgg_config_set_sensor(&config, 7) == SGG_EINVAL);
    CHECK(strstr(sgg_last_error(), "sensor") != NULL);
    CHECK(sgg_config_set_sensor(&config, -1) == SGG_EINVAL);
    CHECK(sgg_config_set_sensor(&config, SGG_SENSOR_REALSENSE_D435 + 1) == SGG_EINVAL);

    config.width = 100000;
    ctx = sgg_ctx_new(&config, &status);
    CHECK(ctx == NULL && status == SGG_EINVAL);
    CHECK(strstr(sgg_last_error(), "width") != NULL);

    sgg_config_init(&config);
    config.camera_distance_min = NAN;
    CHECK(sgg_config_validate(&config) == SGG_EINVAL);
    CHECK(strstr(sgg_last_error(), "camera_distance_min") != NULL);

    sgg_config_init(&config);
    config.struct_size = 8;
    CHECK(sgg_config_validate(&config) == SGG_EINVAL);
    CHECK(strstr(sgg_last_error(), "struct_size") != NULL);

    sgg_config_init(&config);
    config.object_source = SGG_OBJECTS_MESH_DIR;
    config.mesh_dir = "/nonexistent/sgmgrasp-meshes";
    ctx = sgg_ctx_new(&config, &status);
    CHECK(ctx == NULL && status == SGG_EIO);
    CHECK(strstr(sgg_last_error(), "/nonexistent/sgmgrasp-meshes") != NULL);
}

/* The defaults in rc_visard's 320 x 240 Medium mode: fast enough for a test. */
static void small_config(sgg_config* config) {
    sgg_config_init(config);
    sgg_test_set_medium_mode(config);
}

/* Same bytes of images a and b (kind), both present. */
static int same_image(const sgg_sample* a, const sgg_sample* b, int32_t kind) {
    sgg_image x, y;
    size_t row, bytes;
    if (sgg_sample_image(a, kind, &x) != SGG_OK || sgg_sample_image(b, kind, &y) != SGG_OK) return 0;
    if (x.width != y.width || x.height != y.height || x.format != y.format) return 0;
    bytes = (size_t)x.width * (x.format == SGG_FORMAT_U8 ? 1u : x.format == SGG_FORMAT_RGB8 ? 3u : 4u);
    for (row = 0; row < (size_t)x.height; ++row)
        if (memcmp((const uint8_t*)x.data + row * (size_t)x.stride_bytes,
                   (const uint8_t*)y.data + row * (size_t)y.stride_bytes, bytes) != 0)
            return 0;
    return 1;
}

/* skip_views_without_grasps: views with grasps keep every byte, views without keep their
 * geometry and say why their images are missing; the flag needs the annotation. Seeds with
 * and without grasps alternate through one context, with and without supersampling. */
static void test_skip_views_without_grasps(void) {
    static const int32_t skippable[] = {SGG_IMAGE_LEFT, SGG_IMAGE_RIGHT, SGG_IMAGE_DISPARITY, SGG_IMAGE_DEPTH,
                                   SGG_IMAGE_CONFIDENCE};
    sgg_config config;
    sgg_ctx* plain;
    sgg_ctx* skipping;
    sgg_sample* a = sgg_sample_new();
    sgg_sample* b = sgg_sample_new();
    sgg_image image;
    sgg_sample_info info;
    int status = -1, with, without, supersampling;
    size_t k;
    uint64_t seed;

    for (supersampling = 1; supersampling <= 2; ++supersampling) {
        small_config(&config);
        config.sgm.num_disparities = 64;
        config.supersampling = supersampling;
        plain = sgg_ctx_new(&config, &status);
        config.skip_views_without_grasps = 1;
        skipping = sgg_ctx_new(&config, &status);
        CHECK(plain != NULL && skipping != NULL);
        if (!plain || !skipping) return;
        with = without = 0;
        for (seed = 0; seed < 24 && (with < 3 || without < 2); ++seed) {
            CHECK(sgg_ctx_generate(plain, seed, a) == SGG_OK && sgg_ctx_generate(skipping, seed, b) == SGG_OK);
            CHECK(sgg_sample_info_get(b, &info) == SGG_OK);
            CHECK(same_image(a, b, SGG_IMAGE_DEPTH_GT) && same_image(a, b, SGG_IMAGE_MASK));
            for (k = 0; k < sizeof skippable / sizeof skippable[0]; ++k) {
                if (info.grasp_count > 0) {
                    CHECK(same_image(a, b, skippable[k]));
                } else {
                    CHECK(sgg_sample_image(b, skippable[k], &image) == SGG_ESTATE);
                    CHECK(strstr(sgg_sample_last_error(b), "skip_views_without_grasps") != NULL);
                    CHECK(sgg_sample_image(a, skippable[k], &image) == SGG_OK);
                }
            }
            with += info.grasp_count > 0;
            without += info.grasp_count == 0;
        }
        CHECK(with >= 3 && without >= 2);  /* both kinds of view were compared */
        sgg_ctx_free(plain);
        sgg_ctx_free(skipping);
    }
    config.annotate = 0;
    CHECK(sgg_config_validate(&config) == SGG_EINVAL);
    CHECK(strstr(sgg_last_error(), "skip_views_without_grasps") != NULL);
    sgg_sample_free(a);
    sgg_sample_free(b);
}

static void test_generate(void) {
    sgg_config config;
    sgg_ctx* ctx;
    sgg_sample* a;
    sgg_sample* b;
    sgg_image left_a, left_b, depth, mask;
    sgg_sample_info info;
    sgg_object_info object;
    const sgg_grasp* grasps = NULL;
    uint32_t count = 0;
    int status = -1;

    small_config(&config);
    config.sgm.num_disparities = 64;
    ctx = sgg_ctx_new(&config, &status);
    CHECK(ctx != NULL && status == SGG_OK);
    if (!ctx) {
        fprintf(stderr, "sgg_ctx_new: %s\n", sgg_last_error());
        return;
    }
    a = sgg_sample_new();
    b = sgg_sample_new();
    CHECK(sgg_sample_image(a, SGG_IMAGE_LEFT, &left_a) == SGG_ESTATE);
    CHECK(sgg_ctx_generate(ctx, 7, a) == SGG_OK);
    CHECK(sgg_ctx_generate(ctx, 7, b) == SGG_OK);
    CHECK(sgg_sample_image(a, SGG_IMAGE_LEFT, &left_a) == SGG_OK);
    CHECK(sgg_sample_image(b, SGG_IMAGE_LEFT, &left_b) == SGG_OK);
    CHECK(left_a.width == 320 && left_a.height == 240 && left_a.format == SGG_FORMAT_U8);
    CHECK(left_a.stride_bytes >= 320);
    CHECK(same_image(a, b, SGG_IMAGE_LEFT));
    CHECK(sgg_sample_image(a, SGG_IMAGE_DEPTH, &depth) == SGG_OK && depth.format == SGG_FORMAT_F32);
    CHECK(sgg_sample_image(a, SGG_IMAGE_MASK, &mask) == SGG_OK);
    CHECK(sgg_sample_image(a, 99, &mask) == SGG_EINVAL);
    CHECK(strstr(sgg_sample_last_error(a), "kind") != NULL);
    CHECK(sgg_sample_info_get(a, &info) == SGG_OK);
    CHECK(info.seed == 7 && info.object_count == 1 && info.width == 320);
    CHECK(info.ms_total > 0);
    CHECK(sgg_sample_object(a, 0, &object) == SGG_OK && object.instance == 1);
    CHECK(object.family_id >= 0 && object.family_id < sgg_family_count());
    CHECK(sgg_sample_object(a, 5, &object) == SGG_EINVAL);
    CHECK(sgg_sample_grasps(a, &grasps, &count) == SGG_OK);
    CHECK(count == info.grasp_count);
    CHECK(count == 0 || grasps != NULL);
    CHECK(sgg_sample_warnings(a) != NULL && strcmp(sgg_ctx_warnings(ctx), "") == 0);
    sgg_sample_free(a);
    sgg_sample_free(b);
    sgg_ctx_free(ctx);
}

/* A batch on 2 threads gives each seed the bytes sgg_ctx_generate gives on 1 (a seed may
 * repeat); NULL arguments and a sample given twice are refused, naming the problem, and
 * leave every sample of the batch ungenerated; an empty batch needs no arrays. */
static void test_generate_batch(void) {
    sgg_config config;
    sgg_ctx *one, *two;
    sgg_sample* samples[3];
    sgg_sample* alone = sgg_sample_new();
    sgg_sample* twice[2];
    sgg_sample* with_null[2];
    sgg_image image;
    const uint64_t seeds[3] = {11, 4, 11};
    int status = -1, i;

    small_config(&config);
    config.sgm.num_disparities = 64;
    config.max_objects = 2;
    one = sgg_ctx_new(&config, &status);
    config.threads = 2;
    two = sgg_ctx_new(&config, &status);
    CHECK(one != NULL && two != NULL);
    if (!one || !two) return;
    for (i = 0; i < 3; ++i) samples[i] = sgg_sample_new();
    CHECK(sgg_ctx_generate_batch(two, seeds, 3, samples) == SGG_OK);
    for (i = 0; i < 3; ++i) {
        CHECK(sgg_ctx_generate(one, seeds[i], alone) == SGG_OK);
        CHECK(same_image(samples[i], alone, SGG_IMAGE_LEFT));
    }
    CHECK(!same_image(samples[0], samples[1], SGG_IMAGE_LEFT));
    CHECK(sgg_ctx_generate_batch(two, NULL, 0, NULL) == SGG_OK);
    CHECK(sgg_ctx_generate_batch(NULL, seeds, 1, samples) == SGG_ENULL);
    CHECK(sgg_ctx_generate_batch(two, NULL, 1, samples) == SGG_ENULL);
    CHECK(strstr(sgg_ctx_last_error(two), "seeds") != NULL);
    CHECK(sgg_ctx_generate_batch(two, seeds, 1, NULL) == SGG_ENULL);
    with_null[0] = samples[0];
    with_null[1] = NULL;
    CHECK(sgg_ctx_generate_batch(two, seeds, 2, with_null) == SGG_ENULL);
    CHECK(strstr(sgg_ctx_last_error(two), "samples[1]") != NULL);
    CHECK(sgg_sample_image(samples[0], SGG_IMAGE_LEFT, &image) == SGG_ESTATE);
    twice[0] = twice[1] = samples[1];
    CHECK(sgg_ctx_generate_batch(two, seeds, 2, twice) == SGG_EINVAL);
    CHECK(strstr(sgg_ctx_last_error(two), "twice") != NULL);
    CHECK(strstr(sgg_sample_last_error(samples[1]), "twice") != NULL);
    CHECK(sgg_sample_image(samples[1], SGG_IMAGE_LEFT, &image) == SGG_ESTATE);
    CHECK(sgg_ctx_generate_batch(two, seeds, 3, samples) == SGG_OK);  /* usable again after refusals */
    CHECK(sgg_ctx_generate(one, seeds[2], alone) == SGG_OK && same_image(samples[2], alone, SGG_IMAGE_LEFT));
    for (i = 0; i < 3; ++i) sgg_sample_free(samples[i]);
    sgg_sample_free(alone);
    sgg_ctx_free(one);
    sgg_ctx_free(two);
}

/* The finger test through the ABI: labelled grasps (at their shallower contact's depth)
 * never meet another object, a wall or the support in generated scenes of three objects,
 * on the plane and in the bin, and most are clear (the rest graze their own object: a
 * rectangle cannot carry the contact line's tilt, and thin objects leave 1 mm); a
 * rectangle wider than the image, a bad depth, a centre outside the image, NULL and an
 * ungenerated sample are refused, naming the problem; the context may go first. */
static void test_finger_test(void) {
    sgg_config config;
    sgg_ctx* ctx;
    sgg_sample* sample = sgg_sample_new();
    sgg_sample* fresh = sgg_sample_new();
    const sgg_grasp* grasps = NULL;
    uint32_t count = 0, i, labelled = 0, clear_count = 0;
    int32_t clear = -1, blocker = -1;
    int status = 0, bin;
    sgg_grasp g;
    memset(&g, 0, sizeof g);
    CHECK(sgg_sample_finger_test(fresh, &g, 0.0f, &clear, &blocker) == SGG_ESTATE);
    CHECK(sgg_sample_finger_test(NULL, &g, 0.0f, &clear, &blocker) == SGG_ENULL);
    for (bin = 0; bin < 2; ++bin) {
        uint64_t seed;
        small_config(&config);
        config.min_objects = config.max_objects = 3;
        config.use_bin = bin;
        config.matcher = SGG_MATCHER_NONE;
        ctx = sgg_ctx_new(&config, &status);
        CHECK(ctx != NULL);
        if (!ctx) return;
        for (seed = 0; seed < 6; ++seed) {
            CHECK(sgg_ctx_generate(ctx, seed, sample) == SGG_OK);
            CHECK(sgg_sample_grasps(sample, &grasps, &count) == SGG_OK);
            for (i = 0; i < count; ++i) {
                const float depth = grasps[i].contact_a[2] < grasps[i].contact_b[2] ? grasps[i].contact_a[2]
                                                                                   : grasps[i].contact_b[2];
                CHECK(sgg_sample_finger_test(sample, &grasps[i], depth, &clear, &blocker) == SGG_OK);
                CHECK(clear ? blocker == 0 : blocker == grasps[i].object);
                clear_count += (uint32_t)clear;
                ++labelled;
            }
        }
        sgg_ctx_free(ctx);  /* the sample keeps its scene */
    }
    CHECK(labelled > 20);
    CHECK(clear_count >= labelled * 9 / 10);  /* 95.6 % of 206 labels in 40 scenes when written */
    CHECK(count > 0);  /* the last scene has labels to spoil below */
    if (count == 0) return;
    g = grasps[0];
    CHECK(sgg_sample_finger_test(sample, &g, 0.0f, &clear, NULL) == SGG_OK);  /* the depth under the centre */
    g.opening = 1e4f;
    CHECK(sgg_sample_finger_test(sample, &g, 0.0f, &clear, &blocker) == SGG_EINVAL);
    CHECK(strstr(sgg_sample_last_error(sample), "opening") != NULL);
    g = grasps[0];
    CHECK(sgg_sample_finger_test(sample, &g, -1.0f, &clear, &blocker) == SGG_EINVAL);
    CHECK(strstr(sgg_sample_last_error(sample), "depth_m") != NULL);
    g.center_x = 400.0f;
    CHECK(sgg_sample_finger_test(sample, &g, 0.0f, &clear, &blocker) == SGG_EINVAL);
    CHECK(strstr(sgg_sample_last_error(sample), "outside") != NULL);
    CHECK(sgg_sample_finger_test(sample, NULL, 0.0f, &clear, &blocker) == SGG_ENULL);
    CHECK(sgg_sample_finger_test(sample, &grasps[0], 0.0f, NULL, &blocker) == SGG_ENULL);
    sgg_sample_free(sample);
    sgg_sample_free(fresh);
}

static void test_matcher(void) {
    enum { W = 96, H = 64, SHIFT = 8 };
    sgg_config config;
    sgg_matcher* m;
    int status;
    static uint8_t left[H][W], right[H][W];
    static float disparity[H][W];
    int x, y, good = 0, valid = 0;
    unsigned state = 12345u;
    for (y = 0; y < H; ++y)
        for (x = 0; x < W + SHIFT; ++x) {
            state = state * 1103515245u + 12345u;
            if (x < W) left[y][x] = (uint8_t)(state >> 24);
            if (x - SHIFT >= 0 && x - SHIFT < W) right[y][x - SHIFT] = (uint8_t)(state >> 24);
        }
    sgg_config_init(&config);
    config.sgm.num_disparities = 32;
    m = sgg_matcher_new(&config, &status);
    CHECK(m != NULL && status == SGG_OK);
    if (!m) return;
    CHECK(sgg_matcher_compute(m, &left[0][0], W, &right[0][0], W, W, H, &disparity[0][0], 4 * W, NULL, 0) == SGG_OK);
    for (y = 8; y < H - 8; ++y)
        for (x = 40; x < W - 8; ++x)
            if (disparity[y][x] > 0) {
                ++valid;
                good += fabsf(disparity[y][x] - SHIFT) < 0.5f;
            }
    CHECK(valid > 0 && good > valid * 9 / 10);
    CHECK(sgg_matcher_compute(m, &left[0][0], 2, &right[0][0], W, W, H, &disparity[0][0], 4 * W, NULL, 0) == SGG_EINVAL);
    CHECK(strstr(sgg_matcher_last_error(m), "left_stride") != NULL);
    CHECK(sgg_matcher_compute(m, NULL, W, &right[0][0], W, W, H, &disparity[0][0], 4 * W, NULL, 0) == SGG_ENULL);
    sgg_matcher_free(m);
}

/* Hardening: the parameter table, warnings, corrupt meshes and narrow images through the ABI. */
static void test_hardening(void) {
    sgg_config config;
    sgg_ctx* ctx;
    sgg_matcher* m;
    int status = 0, width;
    int32_t i, count = sgg_config_field_count();
    double lo = 0, hi = 0, def = 0;
    char dir_template[] = "/tmp/sgmgrasp_test_api_XXXXXX";
    char path[256];
    const char* dir;
    FILE* f;
    static uint8_t img[24 * 200];
    static float disparity[24 * 200];

    CHECK(count >= 90);
    for (i = 0; i < count; ++i) {
        const char* name = sgg_config_field_name(i);
        CHECK(name != NULL && sgg_config_field_bounds(name, &lo, &hi, &def) == SGG_OK && lo <= def && def <= hi);
    }
    CHECK(sgg_config_field_name(count) == NULL && sgg_config_field_name(-1) == NULL);
    CHECK(sgg_config_field_bounds("sgm.p2_adaptive", &lo, &hi, NULL) == SGG_OK && lo == 0 && hi == 1);
    CHECK(sgg_config_field_bounds("sgbm.disp12_max_diff", &lo, NULL, NULL) == SGG_OK && lo == -1);
    CHECK(sgg_config_field_bounds("bogus", &lo, &hi, &def) == SGG_EINVAL);
    CHECK(strstr(sgg_last_error(), "bogus") != NULL);
    CHECK(sgg_config_field_bounds(NULL, &lo, &hi, &def) == SGG_ENULL);

    sgg_config_init(&config);
    config.sgm.subpixel = 7;
    CHECK(sgg_config_validate(&config) == SGG_EINVAL && strstr(sgg_last_error(), "sgm.subpixel") != NULL);
    sgg_config_init(&config);
    config.mesh_scale = 1e-7;
    CHECK(sgg_config_validate(&config) == SGG_EINVAL && strstr(sgg_last_error(), "1e-07") != NULL);

    /* An empty mesh file is corrupt content (SGG_EMESH), not an unreadable file. */
    dir = mkdtemp(dir_template);
    CHECK(dir != NULL);
    if (dir) {
        snprintf(path, sizeof(path), "%s/empty.obj", dir);
        f = fopen(path, "w");
        if (f) fclose(f);
        sgg_config_init(&config);
        config.object_source = SGG_OBJECTS_MESH_DIR;
        config.mesh_dir = dir;
        ctx = sgg_ctx_new(&config, &status);
        CHECK(ctx == NULL && status == SGG_EMESH && strstr(sgg_last_error(), "empty.obj") != NULL);
        CHECK(strcmp(sgg_ctx_warnings(NULL), "") == 0);
        remove(path);
        rmdir(dir);
    }

    /* OpenCV SGBM on every width around its disparity range: matched or SGG_EINVAL, never a crash. */
    sgg_config_init(&config);
    config.matcher = SGG_MATCHER_OPENCV_SGBM;
    m = sgg_matcher_new(&config, &status);
    CHECK(m != NULL && status == SGG_OK);
    if (!m) return;
    for (i = 0; i < (int32_t)sizeof(img); ++i) img[i] = (uint8_t)(i * 37 % 251);
    for (width = 1; width <= 200; ++width) {
        const int rc = sgg_matcher_compute(m, img, width, img, width, width, 24, disparity, 4 * width, NULL, 0);
        CHECK(width > 128 ? rc == SGG_OK : rc == SGG_EINVAL);
        if (width <= 128) CHECK(strstr(sgg_matcher_last_error(m), "width") != NULL);
    }
    sgg_matcher_free(m);
}

/* The colour camera through the ABI: off, its images and camera are SGG_ESTATE with a reason;
 * on as the left camera itself (colour.width = 0, an rc_visard colour model), its ground-truth
 * depth is the left camera's and the registered depth the depth, byte for byte, and the image
 * is RGB8 with a stride of 3 bytes a pixel. */
static void test_colour(void) {
    sgg_config config;
    sgg_ctx* ctx;
    sgg_sample* sample = sgg_sample_new();
    sgg_image image;
    int status = 0;
    int32_t width = 0, height = 0;
    double intrinsics[4] = {0, 0, 0, 0}, position[3] = {1, 1, 1};
    small_config(&config);
    config.sgm.num_disparities = 64;
    ctx = sgg_ctx_new(&config, &status);
    CHECK(ctx != NULL && sgg_ctx_generate(ctx, 8, sample) == SGG_OK);
    CHECK(sgg_sample_image(sample, SGG_IMAGE_COLOUR, &image) == SGG_ESTATE);
    CHECK(strstr(sgg_sample_last_error(sample), "colour.enabled") != NULL);
    CHECK(sgg_sample_image(sample, SGG_IMAGE_DEPTH_REGISTERED, &image) == SGG_ESTATE);
    CHECK(sgg_sample_colour_camera(sample, &width, &height, intrinsics, position) == SGG_ESTATE);
    CHECK(sgg_sample_image(sample, SGG_IMAGE_DEPTH_REGISTERED + 1, &image) == SGG_EINVAL);
    sgg_ctx_free(ctx);

    config.colour.enabled = 1;
    ctx = sgg_ctx_new(&config, &status);
    CHECK(ctx != NULL && status == SGG_OK);
    CHECK(sgg_ctx_generate(ctx, 8, sample) == SGG_OK);
    CHECK(sgg_sample_image(sample, SGG_IMAGE_COLOUR, &image) == SGG_OK);
    CHECK(image.format == SGG_FORMAT_RGB8 && image.width == config.width && image.height == config.height);
    CHECK(image.stride_bytes == 3 * (int64_t)config.width);
    CHECK(sgg_sample_colour_camera(sample, &width, &height, intrinsics, position) == SGG_OK);
    CHECK(width == config.width && height == config.height && intrinsics[0] == config.focal_px &&
          intrinsics[2] == config.cx && intrinsics[3] == config.cy);
    CHECK(position[0] == 0 && position[1] == 0 && position[2] == 0);
    CHECK(sgg_sample_colour_camera(sample, NULL, NULL, NULL, NULL) == SGG_OK);
    {
        sgg_image a, b;
        size_t i, n = (size_t)config.width * (size_t)config.height;
        int same_gt = 1, same_depth = 1;
        CHECK(sgg_sample_image(sample, SGG_IMAGE_DEPTH_GT, &a) == SGG_OK);
        CHECK(sgg_sample_image(sample, SGG_IMAGE_COLOUR_DEPTH_GT, &b) == SGG_OK);
        for (i = 0; i < n; ++i) same_gt &= ((const float*)a.data)[i] == ((const float*)b.data)[i];
        CHECK(sgg_sample_image(sample, SGG_IMAGE_DEPTH, &a) == SGG_OK);
        CHECK(sgg_sample_image(sample, SGG_IMAGE_DEPTH_REGISTERED, &b) == SGG_OK);
        for (i = 0; i < n; ++i) same_depth &= ((const float*)a.data)[i] == ((const float*)b.data)[i];
        CHECK(same_gt && same_depth);
    }
    sgg_ctx_free(ctx);

    config.colour.width = 8; /* too small an image of its own */
    config.colour.height = 8;
    ctx = sgg_ctx_new(&config, &status);
    CHECK(ctx == NULL && status == SGG_EINVAL && strstr(sgg_last_error(), "colour.width") != NULL);
    sgg_sample_free(sample);
}

int main(void) {
    test_version_and_status();
    test_free_null_and_null_handles();
    test_config_errors();
    test_config_init_of_another_size();
    test_generate();
    test_skip_views_without_grasps();
    test_generate_batch();
    test_colour();
    test_finger_test();
    test_matcher();
    test_hardening();
    printf("test_api: %d passed, %d failed\n", passes, failures);
    return failures ? 1 : 0;
}
