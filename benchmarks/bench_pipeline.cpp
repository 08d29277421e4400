// Per-stage speed of sample generation for 640x480 rc_visard65 scenes with 1
// and 3 objects, on 1 and 2 threads: median milliseconds per stage and
// samples/s over N seeds, one sample at a time (generate: the stages share the
// threads) and as one batch of the N seeds (generate_batch: one sample per
// thread).  --colour measures every line twice, the colour camera off and on (its image is
// in render, its registration in match), so its cost is a same-run difference.
// Usage: bench_pipeline [samples=20] [--bin] [--colour]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "config.hpp"
#include "context.hpp"

using namespace sgg::detail;

namespace {

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    int samples = 20;
    bool bin = false;
    std::vector<int> colour_modes = {0};
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--bin") == 0)
            bin = true;
        else if (std::strcmp(argv[i], "--colour") == 0)
            colour_modes = {0, 1};
        else
            samples = std::max(1, std::atoi(argv[i]));
    }
    std::printf("sample generation, 640x480 rc_visard65, %s, %d seeds each (median ms per stage)\n",
                bin ? "bin" : "plane", samples);
    std::printf("%8s %8s %6s %8s %8s %8s %8s %8s %10s %9s %9s\n", "objects", "threads", "colour", "scene", "physics",
                "render", "match", "annotate", "total", "samples/s", "batch/s");
    for (int objects : {1, 3})
        for (int threads : {1, 2})
            for (int colour : colour_modes) {
                sgg_config c = default_config();
                c.min_objects = c.max_objects = objects;
                c.threads = threads;
                c.use_bin = bin;
                c.colour.enabled = colour;
                Context ctx(c);
                Sample s;
                std::vector<double> scene, physics, render, match, annotate, total;
                ctx.generate(999, s);  // warm-up: page in buffers
                const auto t0 = std::chrono::steady_clock::now();
                for (int k = 0; k < samples; ++k) {
                    ctx.generate(uint64_t(k), s);
                    scene.push_back(s.times.scene);
                    physics.push_back(s.times.physics);
                    render.push_back(s.times.render);
                    match.push_back(s.times.match);
                    annotate.push_back(s.times.annotate);
                    total.push_back(s.times.total);
                }
                const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                // The same seeds as one batch, after a warm-up batch of other seeds into the same
                // samples (it builds the lanes and pages in the samples' buffers, as a stream that
                // reuses its samples has them).
                std::vector<Sample> batch(static_cast<size_t>(samples));
                std::vector<Sample*> out;
                std::vector<uint64_t> seeds, warm_up;
                for (int k = 0; k < samples; ++k) {
                    out.push_back(&batch[size_t(k)]);
                    seeds.push_back(uint64_t(k));
                    warm_up.push_back(uint64_t(1000 + k));
                }
                ctx.generate_batch(warm_up.data(), warm_up.size(), out.data());
                const auto t1 = std::chrono::steady_clock::now();
                ctx.generate_batch(seeds.data(), seeds.size(), out.data());
                const double batch_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
                std::printf("%8d %8d %6d %8.2f %8.2f %8.2f %8.2f %8.2f %10.2f %9.2f %9.2f\n", objects, threads, colour, median(scene),
                            median(physics), median(render), median(match), median(annotate), median(total),
                            samples / seconds, samples / batch_seconds);
            }
    return 0;
}
