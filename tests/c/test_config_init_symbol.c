/* A binary built against 0.1.0's header calls the function sgg_config_init(config), which
 * today's header spells as a macro over sgg_config_init_sized. Such a binary must still load
 * and work under the same SONAME, so the function stays exported. This program makes the old
 * call twice: linked directly ("(sgg_config_init)" keeps the macro from expanding, so the
 * binary needs the symbol from the loader, as the old one does; `make test-abi` checks that
 * it is undefined here), and through dlopen/dlsym of the library named on the command line. */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "sgmgrasp.h"

static int failures = 0;
#define CHECK(cond)                                                                   \
    do {                                                                              \
        if (!(cond)) {                                                                \
            ++failures;                                                               \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                             \
    } while (0)

typedef int (*config_init_fn)(sgg_config*);

/* What the old function promised a 0.1.0 binary: every default of its struct, which ends
 * where 0.3.0 appended `colour` (struct_size = offsetof(sgg_config, colour)), and not a byte
 * past it; a config that validates and makes a context at that size, the fields after it
 * taking their defaults; the same field values as the macro's call. A sensor preset applied
 * to it writes nothing past it either. */
static int untouched_after_prefix(const sgg_config* config, unsigned char fill) {
    const unsigned char* bytes = (const unsigned char*)config;
    size_t i;
    for (i = offsetof(sgg_config, colour); i < sizeof(sgg_config); ++i)
        if (bytes[i] != fill) return 0;
    return 1;
}

static void check_filled_by(config_init_fn init, const char* how) {
    sgg_config old_way, new_way;
    int status = 0;
    sgg_ctx* ctx;
    memset(&old_way, 0xa5, sizeof old_way);
    memset(&new_way, 0x5a, sizeof new_way);
    fprintf(stderr, "sgg_config_init %s\n", how);
    CHECK(init(&old_way) == SGG_OK);
    CHECK(sgg_config_init(&new_way) == SGG_OK);
    CHECK(old_way.struct_size == offsetof(sgg_config, colour));
    CHECK(new_way.struct_size == sizeof(sgg_config));
    CHECK(untouched_after_prefix(&old_way, 0xa5));
    CHECK(old_way.width == new_way.width && old_way.height == new_way.height);
    CHECK(old_way.focal_px == new_way.focal_px && old_way.baseline_m == new_way.baseline_m);
    CHECK(old_way.family_mask == new_way.family_mask && old_way.threads == new_way.threads);
    CHECK(old_way.sgm.num_disparities == new_way.sgm.num_disparities);
    CHECK(old_way.skip_views_without_grasps == new_way.skip_views_without_grasps);
    CHECK(sgg_config_validate(&old_way) == SGG_OK);
    CHECK(sgg_config_set_sensor(&old_way, SGG_SENSOR_REALSENSE_D435) == SGG_OK);
    CHECK(old_way.width == 848 && old_way.struct_size == offsetof(sgg_config, colour));
    CHECK(untouched_after_prefix(&old_way, 0xa5));
    CHECK(sgg_config_set_sensor(&old_way, SGG_SENSOR_RC_VISARD65) == SGG_OK);
    old_way.width = 160; /* a small view: the context generates a sample quickly */
    old_way.height = 120;
    old_way.focal_px = 135.75;
    old_way.cx = 79.5;
    old_way.cy = 59.5;
    old_way.sgm.num_disparities = 32;
    ctx = sgg_ctx_new(&old_way, &status);
    CHECK(ctx != NULL && status == SGG_OK);
    if (ctx) {
        sgg_sample* sample = sgg_sample_new();
        sgg_image image;
        CHECK(sgg_ctx_generate(ctx, 3, sample) == SGG_OK);
        CHECK(sgg_sample_image(sample, SGG_IMAGE_DEPTH, &image) == SGG_OK && image.width == 160);
        /* the colour camera is off at its default */
        CHECK(sgg_sample_image(sample, SGG_IMAGE_COLOUR, &image) == SGG_ESTATE);
        sgg_sample_free(sample);
    }
    sgg_ctx_free(ctx);
    old_way.struct_size = offsetof(sgg_config, colour) + 8; /* a size no version had */
    CHECK(sgg_config_validate(&old_way) == SGG_EINVAL);
    CHECK(sgg_config_init_sized(&new_way, offsetof(sgg_config, colour) - 8) == SGG_EINVAL);
    CHECK(init(NULL) == SGG_ENULL);
}

int main(int argc, char** argv) {
    void* library;
    config_init_fn looked_up;
    if (argc != 2) {
        fprintf(stderr, "usage: %s PATH/libsgmgrasp.so.0\n", argv[0]);
        return 2;
    }
    check_filled_by(&(sgg_config_init), "linked directly");

    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "dlopen(%s): %s\n", argv[1], dlerror());
        return 1;
    }
    *(void**)&looked_up = dlsym(library, "sgg_config_init");
    if (!looked_up) {
        fprintf(stderr, "dlsym(sgg_config_init): %s (the 0.1.0 symbol is gone)\n", dlerror());
        return 1;
    }
    check_filled_by(looked_up, "found by dlsym");
    dlclose(library);

    if (failures) {
        fprintf(stderr, "test_config_init_symbol: %d checks failed\n", failures);
        return 1;
    }
    printf("test_config_init_symbol: sgg_config_init exported and filling the 0.1.0 struct\n");
    return 0;
}
