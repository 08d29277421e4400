// Side-by-side benchmark of our SGM (8, 5, 4 and 3 paths) and OpenCV StereoSGBM (3WAY, SGBM, HH) on
// rendered 640x480 pairs, 128 disparities, 1 and 2 threads.
//   build/bench/bench_sgm [--frames N] [--repeats R] [--synthetic] [--only NAME] [--threads T]
// --only keeps the rows whose matcher name contains NAME, --threads one thread count
// (for profiling a single configuration, e.g. perf record ... --only sgm-5path --threads 1).
// The matchers of one thread count run interleaved, R rounds of every pair each (see
// run_round_robin). Prints ms (median over the rounds of the mean per pair, after a
// warm-up), Gdisp/s = W·H·D/s, density, bad-1 and
// bad-2 (|d - gt| > 1 / 2 px, share of valid pixels) and mean absolute depth error on
// non-occluded pixels right of the left strip (x >= D), where the GT depth is known.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/rng.hpp"
#include "stereo/sgbm_opencv.hpp"
#include "stereo/sgm.hpp"
#include "sgmgrasp.h"

using namespace sgg::detail;

namespace {

constexpr int kDisparities = 128;

struct Pair {
    int width = 0, height = 0;
    double baseline_focal = 0;         // b·f, so z = bf / d
    std::vector<uint8_t> left, right;
    std::vector<float> gt;             // GT disparity, 0 where unknown or occluded
};

// Marks pixels whose right-camera ray hits a nearer surface: forward-warp the GT
// disparity into the right image and keep the largest disparity per right pixel.
void remove_occluded(Pair& p) {
    std::vector<float> nearest(size_t(p.width) * p.height, 0.0f);
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            const float d = p.gt[size_t(y) * p.width + x];
            const int xr = int(std::lround(x - d));
            if (d > 0 && xr >= 0) {
                float& n = nearest[size_t(y) * p.width + xr];
                n = std::max(n, d);
            }
        }
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            float& d = p.gt[size_t(y) * p.width + x];
            const int xr = int(std::lround(x - d));
            if (d > 0 && (xr < 0 || nearest[size_t(y) * p.width + xr] > d + 1.0f)) d = 0.0f;
        }
}

std::vector<Pair> rendered_pairs(int frames) {
    sgg_config config;
    sgg_config_init(&config);
    sgg_config_set_sensor(&config, SGG_SENSOR_RC_VISARD65);
    config.matcher = SGG_MATCHER_NONE;
    config.annotate = 0;
    int status = 0;
    sgg_ctx* ctx = sgg_ctx_new(&config, &status);
    if (!ctx) throw std::runtime_error(std::string("sgg_ctx_new: ") + sgg_last_error());
    sgg_sample* sample = sgg_sample_new();
    std::vector<Pair> pairs;
    for (int f = 0; f < frames; ++f) {
        if (sgg_ctx_generate(ctx, uint64_t(1000 + 37 * f), sample) != 0)
            throw std::runtime_error(std::string("sgg_ctx_generate: ") + sgg_sample_last_error(sample));
        sgg_image left, right, depth;
        sgg_sample_image(sample, SGG_IMAGE_LEFT, &left);
        sgg_sample_image(sample, SGG_IMAGE_RIGHT, &right);
        sgg_sample_image(sample, SGG_IMAGE_DEPTH_GT, &depth);
        Pair p;
        p.width = left.width;
        p.height = left.height;
        p.baseline_focal = config.baseline_m * config.focal_px;
        p.left.resize(size_t(p.width) * p.height);
        p.right.resize(p.left.size());
        p.gt.resize(p.left.size());
        for (int y = 0; y < p.height; ++y) {
            std::memcpy(&p.left[size_t(y) * p.width], (const uint8_t*)left.data + y * left.stride_bytes, p.width);
            std::memcpy(&p.right[size_t(y) * p.width], (const uint8_t*)right.data + y * right.stride_bytes, p.width);
            const float* z = (const float*)((const uint8_t*)depth.data + y * depth.stride_bytes);
            for (int x = 0; x < p.width; ++x)
                p.gt[size_t(y) * p.width + x] = z[x] > 0 ? float(p.baseline_focal / z[x]) : 0.0f;
        }
        remove_occluded(p);
        pairs.push_back(std::move(p));
    }
    sgg_sample_free(sample);
    sgg_ctx_free(ctx);
    return pairs;
}

// Fallback: random-dot fronto-parallel planes (a far plane and nearer boxes) with analytic GT.
std::vector<Pair> synthetic_pairs(int frames) {
    std::vector<Pair> pairs;
    for (int f = 0; f < frames; ++f) {
        Pair p;
        p.width = 640;
        p.height = 480;
        p.baseline_focal = 0.065 * 543.0;
        Rng rng(derive_seed(99, uint64_t(f)));
        const int boxes = 4;
        std::vector<int> bx(boxes), by(boxes), bw(boxes), bh(boxes);
        std::vector<double> bd(boxes);
        for (int b = 0; b < boxes; ++b) {
            bw[b] = int(rng.uniform_int(60, 200)), bh[b] = int(rng.uniform_int(60, 200));
            bx[b] = int(rng.uniform_int(130, 640 - bw[b])), by[b] = int(rng.uniform_int(0, 480 - bh[b]));
            bd[b] = rng.uniform(45.0, 100.0);
        }
        const double far_d = 40.0;
        const uint64_t dots = derive_seed(5, uint64_t(f));
        // A surface point's texture is keyed by its left-image column (u) and row.
        auto surface = [&](double u, int y) {
            double d = far_d;
            for (int b = 0; b < boxes; ++b)
                if (u >= bx[b] && u < bx[b] + bw[b] && y >= by[b] && y < by[b] + bh[b]) d = std::max(d, bd[b]);
            return d;
        };
        auto radiance = [&](double u, int y) {
            const int cell = int(std::floor(u * 1.5));
            return hash_uniform(dots, uint64_t(y) * 4096 + uint64_t(cell + 1024)) > 0.5f ? 200.0 : 40.0;
        };
        p.left.resize(size_t(640) * 480);
        p.right.resize(p.left.size());
        p.gt.resize(p.left.size());
        for (int y = 0; y < 480; ++y)
            for (int x = 0; x < 640; ++x) {
                double l = 0, r = 0;
                for (int s = 0; s < 4; ++s) {
                    const double u = x - 0.375 + 0.25 * s;
                    l += radiance(u, y);
                    // Right pixel at column u sees the nearest surface whose left column is u + d.
                    double best = -1, ur = 0;
                    for (double d : {far_d, bd[0], bd[1], bd[2], bd[3]})
                        if (d > best && surface(u + d, y) == d) best = d, ur = u + d;
                    r += radiance(ur, y);
                }
                p.left[size_t(y) * 640 + x] = uint8_t(l / 4);
                p.right[size_t(y) * 640 + x] = uint8_t(r / 4);
                p.gt[size_t(y) * 640 + x] = float(surface(x, y));
            }
        remove_occluded(p);
        pairs.push_back(std::move(p));
    }
    return pairs;
}

struct Quality {
    double evaluated = 0, valid = 0, bad1 = 0, bad2 = 0, depth_error = 0;
};

void accumulate(const Pair& p, const std::vector<float>& disp, Quality& q) {
    for (int y = 0; y < p.height; ++y)
        for (int x = kDisparities; x < p.width; ++x) {
            const size_t i = size_t(y) * p.width + x;
            const float gt = p.gt[i];
            if (gt <= 0 || gt >= kDisparities - 1) continue;
            ++q.evaluated;
            if (disp[i] <= 0) continue;
            ++q.valid;
            const double e = std::fabs(disp[i] - gt);
            q.bad1 += e > 1.0;
            q.bad2 += e > 2.0;
            q.depth_error += std::fabs(p.baseline_focal / disp[i] - p.baseline_focal / gt);
        }
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

struct Contender {
    std::string name;
    std::function<void(const Pair&, std::vector<float>&)> match;
    std::vector<double> times;  // per round: mean seconds per pair
    Quality quality;
};

// Times the contenders of one thread count interleaved: every round runs each of them
// once on every pair, so a slow spell of this shared machine hits all of them alike;
// the speed-up over OpenCV's fastest mode is the median of the per-round ratios.
void run_round_robin(int threads, const std::vector<Pair>& pairs, int repeats,
                     std::vector<Contender>& contenders) {
    std::vector<std::vector<float>> disp(contenders.size());
    for (size_t c = 0; c < contenders.size(); ++c) {
        disp[c].assign(size_t(pairs[0].width) * pairs[0].height, 0.0f);
        contenders[c].match(pairs[0], disp[c]);  // warm-up (allocations, OpenCV thread pool)
    }
    for (int r = 0; r < repeats; ++r)
        for (size_t c = 0; c < contenders.size(); ++c) {
            double round = 0;
            for (const Pair& p : pairs) {
                const auto t0 = std::chrono::steady_clock::now();
                contenders[c].match(p, disp[c]);
                round += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                if (r == 0) accumulate(p, disp[c], contenders[c].quality);
            }
            contenders[c].times.push_back(round / double(pairs.size()));
        }
    const Pair& p = pairs.front();
    const Contender* fastest_opencv = nullptr;
    for (const Contender& c : contenders) {
        const double t = median(c.times);
        const Quality& q = c.quality;
        std::printf("%-16s %7d %9.2f %8.3f %8.2f%% %7.3f%% %7.3f%% %10.3f\n", c.name.c_str(), threads,
                    t * 1e3, double(p.width) * p.height * kDisparities / t * 1e-9,
                    100 * q.valid / q.evaluated, 100 * q.bad1 / q.valid, 100 * q.bad2 / q.valid,
                    1e3 * q.depth_error / q.valid);
        if (c.name.rfind("opencv", 0) == 0 &&
            (!fastest_opencv || t < median(fastest_opencv->times)))
            fastest_opencv = &c;
    }
    if (!fastest_opencv) return;
    for (const Contender& c : contenders) {
        if (c.name.rfind("sgm", 0) != 0) continue;
        std::vector<double> ratios;
        for (size_t r = 0; r < c.times.size(); ++r) ratios.push_back(fastest_opencv->times[r] / c.times[r]);
        std::sort(ratios.begin(), ratios.end());
        std::printf("  %s vs %s, %d threads: %.2fx faster (median of %zu paired rounds, range %.2f-%.2f)\n",
                    c.name.c_str(), fastest_opencv->name.c_str(), threads, median(ratios),
                    ratios.size(), ratios.front(), ratios.back());
    }
}

}  // namespace

int main(int argc, char** argv) {
    int frames = 3, repeats = 5;
    bool synthetic = false;
    std::string only;
    std::vector<int> thread_counts = {1, 2};
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--frames" && i + 1 < argc) frames = std::max(1, std::atoi(argv[++i]));
        else if (a == "--repeats" && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
        else if (a == "--synthetic") synthetic = true;
        else if (a == "--only" && i + 1 < argc) only = argv[++i];
        else if (a == "--threads" && i + 1 < argc) thread_counts = {std::max(1, std::atoi(argv[++i]))};
        else {
            std::fprintf(stderr,
                         "usage: %s [--frames N] [--repeats R] [--synthetic] [--only NAME] [--threads T]\n",
                         argv[0]);
            return 2;
        }
    }
    const std::vector<Pair> pairs = synthetic ? synthetic_pairs(frames) : rendered_pairs(frames);
    std::printf("SGM vs OpenCV StereoSGBM: %d %s %dx%d pairs, %d disparities, median of %d interleaved rounds\n",
                frames, synthetic ? "synthetic random-dot" : "rendered", pairs[0].width,
                pairs[0].height, kDisparities, repeats);
    SgmParams sgm;
    sgm.num_disparities = kDisparities;
    SgmParams two_threads = sgm;
    two_threads.threads = 2;
    std::printf("ours: census %dx%d, P1 %d, P2 %d, %s kernels, working memory %.1f MB (8 paths, 2 threads)\n",
                sgm.census_width, sgm.census_height, sgm.p1, sgm.p2,
                sgm_avx512_supported() ? "AVX-512" : sgm_avx2_supported() ? "AVX2" : "portable",
                sgm_working_bytes(two_threads, pairs[0].width, pairs[0].height) / 1e6);
    std::printf("%-16s %7s %9s %8s %9s %8s %8s %10s\n", "matcher", "threads", "ms", "Gdisp/s",
                "density", "bad-1", "bad-2", "|dz| mm");
    auto selected = [&](const std::string& name) { return name.find(only) != std::string::npos; };
    for (int threads : thread_counts) {
        std::vector<Contender> contenders;
        for (int paths : {8, 5, 4, 3}) {
            SgmParams params = sgm;
            params.paths = paths;
            params.threads = threads;
            const std::string name = "sgm-" + std::to_string(paths) + "path";
            if (!selected(name)) continue;
            auto matcher = std::make_shared<SgmMatcher>(params);
            contenders.push_back({name, [matcher](const Pair& p, std::vector<float>& d) {
                matcher->match(p.left.data(), p.width, p.right.data(), p.width, p.width, p.height,
                               d.data(), p.width, nullptr, 0);
            }, {}, {}});
        }
        const std::pair<int, const char*> modes[] = {{2, "opencv-3way"}, {0, "opencv-sgbm"}, {1, "opencv-hh"}};
        for (const auto& [mode, name] : modes) {
            if (!selected(name)) continue;
            SgbmParams params;  // block 5, P1 8·25, P2 32·25, uniqueness 5 %, speckle 200 / 1 px
            params.mode = mode;
            params.num_disparities = kDisparities;
            params.threads = threads;
            contenders.push_back({name, [params](const Pair& p, std::vector<float>& d) {
                sgbm_match(p.left.data(), p.width, p.right.data(), p.width, p.width, p.height,
                           params, d.data(), p.width);
            }, {}, {}});
        }
        if (!contenders.empty()) run_round_robin(threads, pairs, repeats, contenders);
    }
    return 0;
}
