/* Output hashes: one line per sample and output (left, right, ground-truth depth, mask,
 * disparity, depth, confidence, the colour camera's images, grasps, objects) over a fixed set of configurations and
 * seeds, and the standalone sgg_matcher on one pair. A change that must leave the output
 * unchanged leaves this listing unchanged, byte for byte.
 *
 * Built against the public C ABI only, so one binary checks any two builds of the
 * library:
 *   cc -std=c99 -O2 -Ilibsgmgrasp/include benchmarks/output_hashes.c -Lbuild -lsgmgrasp \
 *      -o build/output_hashes
 *   LD_LIBRARY_PATH=build build/output_hashes > before.txt   (and again, diff)
 * The hash is 64-bit FNV-1a over the rows of each image (padding bytes excluded).
 *
 * The listing is committed as tests/data/output_hashes.txt; tests/python/test_isa.py compares
 * it line by line on whatever machine runs `make test`. A commit that changes output bytes on
 * purpose regenerates it and says why in its message. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sgmgrasp.h"
#include "../tests/c/test_configs.h" /* the camera modes the tests share */

static uint64_t fnv1a(uint64_t h, const void* data, size_t size) {
    const unsigned char* p = (const unsigned char*)data;
    size_t i;
    for (i = 0; i < size; ++i) h = (h ^ p[i]) * 1099511628211ull;
    return h;
}
static const uint64_t kFnvOffset = 14695981039346656037ull;

static uint64_t hash_image(const sgg_image* image) {
    const size_t pixel = image->format == SGG_FORMAT_F32 ? 4 : image->format == SGG_FORMAT_U8 ? 1 : 3;
    uint64_t h = kFnvOffset;
    int32_t y;
    for (y = 0; y < image->height; ++y)
        h = fnv1a(h, (const unsigned char*)image->data + (size_t)y * (size_t)image->stride_bytes,
                  (size_t)image->width * pixel);
    return h;
}

static void fail(const char* what, int status, const char* detail) {
    fprintf(stderr, "%s: %s (%s)\n", what, sgg_status_str(status), detail);
    exit(1);
}

/* Field by field, so that a field added to sgg_object_info does not change the hash of
 * what was there: `source` (added with the random objects) counts only where an object
 * is a mesh, and a listing from a build before it compares equal. */
static uint64_t hash_object(uint64_t h, const sgg_object_info* o) {
    h = fnv1a(h, &o->instance, sizeof o->instance);
    h = fnv1a(h, &o->family_id, sizeof o->family_id);
#ifdef SGG_FAMILY_RANDOM_CONVEX
    if (o->source != SGG_OBJECTS_PROCEDURAL) h = fnv1a(h, &o->source, sizeof o->source);
#endif
    h = fnv1a(h, o->params, sizeof o->params);
    h = fnv1a(h, o->pose_world, sizeof o->pose_world);
    h = fnv1a(h, o->pose_camera, sizeof o->pose_camera);
    h = fnv1a(h, &o->triangle_count, sizeof o->triangle_count);
    h = fnv1a(h, &o->material_dark, sizeof o->material_dark);
    h = fnv1a(h, &o->material_shiny, sizeof o->material_shiny);
    h = fnv1a(h, &o->albedo, sizeof o->albedo);
    h = fnv1a(h, &o->specular, sizeof o->specular);
    return fnv1a(h, &o->specular_exponent, sizeof o->specular_exponent);
}

/* The colour camera's images came with 0.3.0: a listing from an earlier build has none. */
#if SGG_VERSION_NUMBER >= 300
#define LAST_IMAGE SGG_IMAGE_DEPTH_REGISTERED
#else
#define LAST_IMAGE SGG_IMAGE_CONFIDENCE
#endif
static const char* const kImageNames[] = {"left",       "right",  "depth_gt",        "mask",
                                          "disparity",  "depth",  "confidence",      "colour",
                                          "colour_depth_gt", "depth_registered"};

static void hash_samples(const char* name, const sgg_config* config, uint64_t first_seed, int count) {
    int status = 0, i;
    sgg_ctx* ctx = sgg_ctx_new(config, &status);
    sgg_sample* sample;
    if (!ctx) fail(name, status, sgg_last_error());  /* before sgg_sample_new resets it */
    sample = sgg_sample_new();
    for (i = 0; i < count; ++i) {
        const uint64_t seed = first_seed + (uint64_t)i;
        const sgg_grasp* grasps = NULL;
        sgg_sample_info info;
        uint32_t grasp_count = 0, o;
        uint64_t h;
        int32_t kind;
        status = sgg_ctx_generate(ctx, seed, sample);
        if (status != SGG_OK) fail(name, status, sgg_ctx_last_error(ctx));
        for (kind = SGG_IMAGE_LEFT; kind <= LAST_IMAGE; ++kind) {
            sgg_image image;
            if (sgg_sample_image(sample, kind, &image) != SGG_OK) continue;  /* not produced */
            printf("%s seed %llu %s %016llx\n", name, (unsigned long long)seed, kImageNames[kind],
                   (unsigned long long)hash_image(&image));
        }
        sgg_sample_grasps(sample, &grasps, &grasp_count);
        printf("%s seed %llu grasps %u %016llx\n", name, (unsigned long long)seed, grasp_count,
               (unsigned long long)fnv1a(kFnvOffset, grasps, grasp_count * sizeof(sgg_grasp)));
        sgg_sample_info_get(sample, &info);
        h = kFnvOffset;
        for (o = 0; o < info.object_count; ++o) {
            sgg_object_info object;
            sgg_sample_object(sample, o, &object);
            h = hash_object(h, &object);
        }
        h = fnv1a(h, info.camera_pose, sizeof info.camera_pose);
        printf("%s seed %llu objects %u settled %d %016llx\n", name, (unsigned long long)seed,
               info.object_count, info.physics_settled, (unsigned long long)h);
    }
    sgg_sample_free(sample);
    sgg_ctx_free(ctx);
}

/* The standalone matcher on the left/right pair of one bin sample, with confidence. */
static void hash_matcher(const sgg_config* config, uint64_t seed) {
    int status = 0;
    sgg_ctx* ctx = sgg_ctx_new(config, &status);
    sgg_sample* sample = sgg_sample_new();
    sgg_matcher* matcher;
    sgg_image left, right;
    float *disparity, *confidence;
    size_t pixels;
    if (!ctx) fail("matcher scene", status, sgg_last_error());
    if (sgg_ctx_generate(ctx, seed, sample) != SGG_OK) fail("matcher scene", -1, sgg_ctx_last_error(ctx));
    sgg_sample_image(sample, SGG_IMAGE_LEFT, &left);
    sgg_sample_image(sample, SGG_IMAGE_RIGHT, &right);
    pixels = (size_t)left.width * (size_t)left.height;
    disparity = (float*)malloc(pixels * sizeof(float));
    confidence = (float*)malloc(pixels * sizeof(float));
    matcher = sgg_matcher_new(config, &status);
    if (!matcher) fail("matcher", status, sgg_last_error());
    status = sgg_matcher_compute(matcher, (const uint8_t*)left.data, left.stride_bytes,
                                 (const uint8_t*)right.data, right.stride_bytes, left.width,
                                 left.height, disparity, (int64_t)left.width * 4, confidence,
                                 (int64_t)left.width * 4);
    if (status != SGG_OK) fail("matcher compute", status, sgg_matcher_last_error(matcher));
    printf("matcher paths %d disparity %016llx confidence %016llx\n", config->sgm.paths,
           (unsigned long long)fnv1a(kFnvOffset, disparity, pixels * sizeof(float)),
           (unsigned long long)fnv1a(kFnvOffset, confidence, pixels * sizeof(float)));
    sgg_matcher_free(matcher);
    free(disparity);
    free(confidence);
    sgg_sample_free(sample);
    sgg_ctx_free(ctx);
}

int main(void) {
    sgg_config base, c;
    sgg_config_init(&base);

    hash_samples("plane", &base, 1, 4);

    c = base;
    c.use_bin = 1;
    hash_samples("bin", &c, 100, 4);

    c = base;  /* one sweep, BT term, the left strip, adaptive P2 off */
    c.sgm.paths = 5;
    c.sgm.bt_weight = 0.5f;
    c.sgm.match_left_strip = 1;
    c.sgm.p2_adaptive = 0;
    hash_samples("sgm5_bt", &c, 200, 2);

    c = base;
    c.sgm.paths = 3;
    c.sgm.num_disparities = 80;  /* padded lanes */
    c.sgm.min_disparity = 4;
    hash_samples("sgm3_pad", &c, 250, 1);

    c = base;
    c.sgm.paths = 16;
    c.sgm.census_width = 7;
    c.sgm.census_height = 5;
    hash_samples("sgm16", &c, 260, 1);

    c = base;
    c.matcher = SGG_MATCHER_OPENCV_SGBM;
    hash_samples("sgbm", &c, 300, 2);

    c = base;  /* a long focal length: a narrow view, large disparities */
    c.focal_px = 2000.0;
    c.sgm.num_disparities = 256;
    hash_samples("focal2000", &c, 400, 2);

    c = base;  /* several views of one dropped scene */
    c.views_per_scene = 3;
    c.use_bin = 1;
    hash_samples("views", &c, 500, 3);

    c = base;
    c.threads = 2;
    hash_samples("threads2", &c, 1, 2);  /* the seeds of "plane": the same hashes */

    c = base;  /* 1-3 objects on the plane, and 3 in the bin */
    c.min_objects = 1;
    c.max_objects = 3;
    hash_samples("objects1to3", &c, 600, 3);
    c.min_objects = 3;
    c.use_bin = 1;
    hash_samples("bin3", &c, 650, 2);

    c = base;  /* rc_visard's Medium depth mode (the cpu recipe's sensor mode) */
    sgg_test_set_medium_mode(&c);
    c.sgm.num_disparities = 64;
    hash_samples("medium", &c, 700, 3);

    c = base;  /* the RealSense presets: their image sizes, focal lengths and 7 x 7 census */
    if (sgg_config_set_sensor(&c, SGG_SENSOR_REALSENSE_D435) != SGG_OK) fail("realsense_d435", -1, sgg_last_error());
    hash_samples("realsense_d435", &c, 750, 2);
    c = base;
    if (sgg_config_set_sensor(&c, SGG_SENSOR_REALSENSE_D415) != SGG_OK) fail("realsense_d415", -1, sgg_last_error());
    hash_samples("realsense_d415", &c, 760, 1);

    c = base;  /* the room light's shadows and supersampled radiance */
    c.second_light = 1;
    c.supersampling = 2;
    c.use_bin = 1;
    hash_samples("light_ss2", &c, 800, 2);

#if SGG_VERSION_NUMBER >= 300
    c = base;  /* the colour cameras: the D435's RGB sensor beside the left imager, 3 objects */
    if (sgg_config_set_sensor(&c, SGG_SENSOR_REALSENSE_D435) != SGG_OK) fail("colour_d435", -1, sgg_last_error());
    c.colour.enabled = 1;
    c.min_objects = c.max_objects = 3;
    hash_samples("colour_d435", &c, 770, 1);
    c = base;  /* an rc_visard's left camera in colour, in the bin, Medium mode, shiny objects */
    sgg_test_set_medium_mode(&c);
    c.sgm.num_disparities = 64;
    c.colour.enabled = 1;
    c.use_bin = 1;
    c.min_objects = c.max_objects = 3;
    c.shiny_probability = 1.0;
    hash_samples("colour_rc65_bin", &c, 780, 2);
#endif

#ifdef SGG_FAMILY_RANDOM_CONVEX
    c = base;  /* each object a shape family or a random object, half and half */
    c.min_objects = 1;
    c.max_objects = 3;
    c.object_source = SGG_OBJECTS_MIXED;
    c.source_weight_families = 1.0;
    c.source_weight_random = 1.0;
    hash_samples("mixed_random", &c, 900, 3);
#endif

    c = base;
    c.use_bin = 1;
    hash_matcher(&c, 100);
    c.sgm.paths = 3;
    hash_matcher(&c, 100);
    return 0;
}
