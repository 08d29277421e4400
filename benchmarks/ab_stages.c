/* Stage times of two or more builds of the library in one process, interleaved: for each
 * round and seed every build generates the same sample in turn, and each build keeps each
 * seed's fastest time. Load on a shared machine then hits all builds alike, so their ratios
 * hold where absolute times do not. Each build is opened by path with RTLD_LOCAL (its own
 * copy of the library's code and state); all must share this header's sgg_config and
 * sgg_sample_info layout.
 *
 *   cc -std=c99 -O2 -Ilibsgmgrasp/include benchmarks/ab_stages.c -ldl -o build/ab_stages
 *   build/ab_stages [--rounds N] [--threads N] [--objects N] [--bin] [--medium] [--batch] LIB.so ...
 *
 * To compare with a build whose sgg_config or sgg_sample_info layout differs, compile this
 * file against that build's header and run the two binaries in turn.
 *
 * --medium: the rc_visard's 320 x 240 mode (what the `cpu` training recipe streams). Prints
 * per build and stage the sum over the seeds of their fastest times, and the ratio to the
 * first build.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sgmgrasp.h"
#include "../tests/c/test_configs.h" /* the camera modes the tests share */

enum { kSeeds = 40, kStages = 5, kMaxBuilds = 8 };
static const char* const kStageNames[kStages] = {"physics", "render", "match", "annotate", "total"};

typedef struct {
    const char* path;
    void (*config_init)(sgg_config*);
    sgg_ctx* (*ctx_new)(const sgg_config*, int*);
    int (*ctx_generate)(sgg_ctx*, uint64_t, sgg_sample*);
    void (*ctx_free)(sgg_ctx*);
    const char* (*last_error)(void);
    sgg_sample* (*sample_new)(void);
    int (*sample_info_get)(const sgg_sample*, sgg_sample_info*);
    void (*sample_free)(sgg_sample*);
    int (*ctx_generate_batch)(sgg_ctx*, const uint64_t*, uint32_t, sgg_sample* const*);  /* NULL: none */
    sgg_ctx* ctx;
    sgg_sample* sample;
    sgg_sample* batch[kSeeds];
    double fastest[kStages][kSeeds];
    double fastest_batch_ms;
} Build;

static void* symbol(void* lib, const char* path, const char* name) {
    void* s = dlsym(lib, name);
    if (!s) {
        fprintf(stderr, "%s: no symbol %s\n", path, name);
        exit(1);
    }
    return s;
}

static void open_build(Build* b, const char* path, int threads, int objects, int bin, int medium) {
    sgg_config config;
    int status = 0;
    void* lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        exit(1);
    }
    b->path = path;
    *(void**)&b->config_init = symbol(lib, path, "sgg_config_init");
    *(void**)&b->ctx_new = symbol(lib, path, "sgg_ctx_new");
    *(void**)&b->ctx_generate = symbol(lib, path, "sgg_ctx_generate");
    *(void**)&b->ctx_free = symbol(lib, path, "sgg_ctx_free");
    *(void**)&b->last_error = symbol(lib, path, "sgg_last_error");
    *(void**)&b->sample_new = symbol(lib, path, "sgg_sample_new");
    *(void**)&b->sample_info_get = symbol(lib, path, "sgg_sample_info_get");
    *(void**)&b->sample_free = symbol(lib, path, "sgg_sample_free");
    *(void**)&b->ctx_generate_batch = dlsym(lib, "sgg_ctx_generate_batch");
    b->config_init(&config);
    config.min_objects = config.max_objects = objects;
    config.threads = threads;
    config.use_bin = bin;
    if (medium) sgg_test_set_medium_recipe(&config);
    b->ctx = b->ctx_new(&config, &status);
    if (!b->ctx) {
        fprintf(stderr, "%s: status %d: %s\n", path, status, b->last_error());
        exit(1);
    }
    b->sample = b->sample_new();
    b->fastest_batch_ms = 0;
}

static double now_ms(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e3 + (double)t.tv_nsec / 1e6;
}

static void time_batch(Build* b, int round) {
    uint64_t seeds[kSeeds];
    double start, ms;
    int i;
    if (!b->ctx_generate_batch) return;
    for (i = 0; i < kSeeds; ++i) {
        seeds[i] = (uint64_t)i;
        if (!b->batch[i]) b->batch[i] = b->sample_new();
    }
    start = now_ms();
    if (b->ctx_generate_batch(b->ctx, seeds, kSeeds, b->batch) != SGG_OK) {
        fprintf(stderr, "%s: batch generation failed\n", b->path);
        exit(1);
    }
    ms = now_ms() - start;
    if (round == 0 || ms < b->fastest_batch_ms) b->fastest_batch_ms = ms;
}

static void time_seed(Build* b, int round, int seed) {
    sgg_sample_info info;
    double ms[kStages];
    int stage;
    if (b->ctx_generate(b->ctx, (uint64_t)seed, b->sample) != SGG_OK) {
        fprintf(stderr, "%s seed %d: generation failed\n", b->path, seed);
        exit(1);
    }
    b->sample_info_get(b->sample, &info);
    ms[0] = info.ms_physics;
    ms[1] = info.ms_render;
    ms[2] = info.ms_match;
    ms[3] = info.ms_annotate;
    ms[4] = info.ms_total;
    for (stage = 0; stage < kStages; ++stage)
        if (round == 0 || ms[stage] < b->fastest[stage][seed]) b->fastest[stage][seed] = ms[stage];
}

static double stage_sum(const Build* b, int stage) {
    double sum = 0;
    int i;
    for (i = 0; i < kSeeds; ++i) sum += b->fastest[stage][i];
    return sum;
}

int main(int argc, char** argv) {
    static Build builds[kMaxBuilds];
    int rounds = 3, threads = 1, objects = 3, bin = 0, medium = 0, batch = 0, count = 0, a, round, seed, stage, k;
    for (a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--rounds") == 0 && a + 1 < argc) rounds = atoi(argv[++a]);
        else if (strcmp(argv[a], "--threads") == 0 && a + 1 < argc) threads = atoi(argv[++a]);
        else if (strcmp(argv[a], "--objects") == 0 && a + 1 < argc) objects = atoi(argv[++a]);
        else if (strcmp(argv[a], "--bin") == 0) bin = 1;
        else if (strcmp(argv[a], "--medium") == 0) medium = 1;
        else if (strcmp(argv[a], "--batch") == 0) batch = 1;
        else if (count < kMaxBuilds) open_build(&builds[count++], argv[a], threads, objects, bin, medium);
    }
    if (count < 1 || rounds < 1) {
        fprintf(stderr, "usage: ab_stages [--rounds N] [--threads N] [--objects N] [--bin] [--medium] [--batch] LIB.so ...\n");
        return 2;
    }
    for (k = 0; k < count; ++k) time_seed(&builds[k], 0, 0);  /* warm-up: page in buffers */
    for (round = 0; round < rounds; ++round) {
        for (seed = 0; seed < kSeeds; ++seed)
            for (k = 0; k < count; ++k) time_seed(&builds[k], round, seed);
        if (batch)
            for (k = 0; k < count; ++k) time_batch(&builds[k], round);
    }
    printf("%s, %d x %d, %d objects, %d thread(s), %d seeds, fastest of %d (sum ms, ratio to the first)\n",
           bin ? "bin" : "plane", medium ? 320 : 640, medium ? 240 : 480, objects, threads, kSeeds, rounds);
    for (k = 0; k < count; ++k) {
        printf("%s\n", builds[k].path);
        for (stage = 0; stage < kStages; ++stage)
            printf("  %-8s %8.1f  x%.3f\n", kStageNames[stage], stage_sum(&builds[k], stage),
                   stage_sum(&builds[k], stage) / stage_sum(&builds[0], stage));
        printf("  samples/s one at a time %.2f", 1000.0 * kSeeds / stage_sum(&builds[k], kStages - 1));
        if (batch && builds[k].ctx_generate_batch) printf(", as one batch %.2f", 1000.0 * kSeeds / builds[k].fastest_batch_ms);
        printf("\n");
        for (seed = 0; seed < kSeeds; ++seed)
            if (builds[k].batch[seed]) builds[k].sample_free(builds[k].batch[seed]);
        builds[k].sample_free(builds[k].sample);
        builds[k].ctx_free(builds[k].ctx);
    }
    return 0;
}
