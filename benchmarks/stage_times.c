/* Stage times per scene, the same scenes in any build: the like-for-like comparison of two
 * builds, robust on a shared machine. The scenes (objects, initial
 * poses, views) depend only on the seed, so two builds whose scene code agrees generate the
 * same samples; this prints, for 3-object scenes of seeds 0..39 on the plane and in the bin
 * (1 thread unless told, the default config otherwise), each stage's time per seed as the fastest over
 * R rounds (the minimum filters out a shared machine's noise), then its sum over the seeds
 * and its median. Written against the parts of the C API that every release has, so that it
 * builds against an old header too:
 *   cc -std=c99 -O2 -Ilibsgmgrasp/include benchmarks/stage_times.c -Lbuild -lsgmgrasp \
 *      -o build/stage_times
 *   LD_LIBRARY_PATH=build build/stage_times [rounds=3] [threads=1]
 * For two builds, build it against each and run them one after the other. */
#include <stdio.h>
#include <stdlib.h>

#include "sgmgrasp.h"

enum { kSeeds = 40, kStages = 5 };

static const char* const kStageNames[kStages] = {"physics", "render", "match", "annotate", "total"};

static int compare(const void* a, const void* b) {
    const double x = *(const double*)a, y = *(const double*)b;
    return (x > y) - (x < y);
}

static void run(const char* name, int use_bin, int rounds, int threads) {
    sgg_config config;
    int status = 0, round, i, stage;
    double fastest[kStages][kSeeds];
    sgg_ctx* ctx;
    sgg_sample* sample;
    sgg_config_init(&config);
    config.min_objects = config.max_objects = 3;
    config.threads = threads;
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
            double ms[kStages];
            status = sgg_ctx_generate(ctx, (uint64_t)i, sample);
            if (status != SGG_OK) {
                fprintf(stderr, "%s seed %d: status %d: %s\n", name, i, status, sgg_ctx_last_error(ctx));
                exit(1);
            }
            sgg_sample_info_get(sample, &info);
            ms[0] = info.ms_physics;
            ms[1] = info.ms_render;
            ms[2] = info.ms_match;
            ms[3] = info.ms_annotate;
            ms[4] = info.ms_total;
            for (stage = 0; stage < kStages; ++stage)
                if (round == 0 || ms[stage] < fastest[stage][i]) fastest[stage][i] = ms[stage];
        }
    for (stage = 0; stage < kStages; ++stage) {
        double sorted[kSeeds], sum = 0;
        for (i = 0; i < kSeeds; ++i) {
            sum += fastest[stage][i];
            sorted[i] = fastest[stage][i];
        }
        qsort(sorted, kSeeds, sizeof sorted[0], compare);
        printf("%-6s 3 objects, %d thread(s), %d seeds, fastest of %d: %-8s sum %8.1f ms  median %6.2f ms\n", name,
               threads, kSeeds, rounds, kStageNames[stage], sum, (sorted[kSeeds / 2 - 1] + sorted[kSeeds / 2]) / 2);
    }
    sgg_sample_free(sample);
    sgg_ctx_free(ctx);
}

int main(int argc, char** argv) {
    const int rounds = argc > 1 ? atoi(argv[1]) : 3;
    const int threads = argc > 2 ? atoi(argv[2]) : 1;
    if (rounds < 1 || threads < 1) {
        fprintf(stderr, "usage: stage_times [rounds >= 1] [threads >= 1]\n");
        return 2;
    }
    run("plane", 0, rounds, threads);
    run("bin", 1, rounds, threads);
    return 0;
}
