/* Physics time per scene, the same scenes in any build: issue 22 item 3's like-for-like
 * comparison. The drop's scenes (objects, initial poses) depend only on the seed, so two
 * builds whose scene code agrees drop the same objects; this prints, for 3-object scenes
 * of seeds 0..39 on the plane and in the bin (1 thread), each seed's fastest physics time
 * over R rounds (the minimum filters out a shared machine's noise), then their sum and
 * median. Written against the parts of the C API that every release has, so that it
 * builds against an old header too:
 *   cc -std=c99 -O2 -Ilibsgmgrasp/include benchmarks/physics_times.c -Lbuild -lsgmgrasp \
 *      -o build/physics_times
 *   LD_LIBRARY_PATH=build build/physics_times [rounds=3]
 * For two builds, build it against each and run them one after the other. */
#include <stdio.h>
#include <stdlib.h>

#include "sgmgrasp.h"

enum { kSeeds = 40 };

static int compare(const void* a, const void* b) {
    const double x = *(const double*)a, y = *(const double*)b;
    return (x > y) - (x < y);
}

static void run(const char* name, int use_bin, int rounds) {
    sgg_config config;
    int status = 0, round, i;
    double fastest[kSeeds], sorted[kSeeds], sum = 0;
    sgg_ctx* ctx;
    sgg_sample* sample;
    sgg_config_init(&config);
    config.min_objects = config.max_objects = 3;
    config.threads = 1;
    config.use_bin = use_bin;
    ctx = sgg_ctx_new(&config, &status);
    if (!ctx) {
        fprintf(stderr, "%s: status %d: %s\n", name, status, sgg_last_error());
        exit(1);
    }
    sample = sgg_sample_new();
    for (round = 0; round < rounds; ++round)
        for (i = 0; i < kSeeds; ++i) {
            sgg_sample_info info;
            status = sgg_ctx_generate(ctx, (uint64_t)i, sample);
            if (status != SGG_OK) {
                fprintf(stderr, "%s seed %d: status %d: %s\n", name, i, status, sgg_ctx_last_error(ctx));
                exit(1);
            }
            sgg_sample_info_get(sample, &info);
            if (round == 0 || info.ms_physics < fastest[i]) fastest[i] = info.ms_physics;
        }
    for (i = 0; i < kSeeds; ++i) {
        sum += fastest[i];
        sorted[i] = fastest[i];
    }
    qsort(sorted, kSeeds, sizeof sorted[0], compare);
    printf("%-6s 3 objects, %d seeds, fastest of %d: sum %8.1f ms  median %6.2f ms\n", name, kSeeds, rounds, sum,
           (sorted[kSeeds / 2 - 1] + sorted[kSeeds / 2]) / 2);
    sgg_sample_free(sample);
    sgg_ctx_free(ctx);
}

int main(int argc, char** argv) {
    const int rounds = argc > 1 ? atoi(argv[1]) : 3;
    if (rounds < 1) {
        fprintf(stderr, "usage: physics_times [rounds >= 1]\n");
        return 2;
    }
    run("plane", 0, rounds);
    run("bin", 1, rounds);
    return 0;
}
