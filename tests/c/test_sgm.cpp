// Tests of the Semi-Global Matching stage (sgm.hpp) and the OpenCV StereoSGBM wrapper
// (sgbm_opencv.hpp) on synthetic pairs with known disparity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/rng.hpp"
#include "expect_error.hpp"
#include "stereo/sgbm_opencv.hpp"
#include "stereo/sgm.hpp"
#include "stereo/sgm_kernels.hpp"

using namespace sgg::detail;
using sgg::test::expect_error;

namespace {

// Smooth random texture: bilinear interpolation of a random grid with `cell` px spacing.
class Texture {
public:
    Texture(uint64_t seed, double cell) : cell_(cell) {
        Rng rng(seed);
        values_.resize(kSize * kSize);
        for (auto& v : values_) v = float(rng.uniform(0.0, 255.0));
    }
    double at(double u, double v) const {
        const double gu = u / cell_ + 64.0, gv = v / cell_ + 64.0;
        const int iu = int(std::floor(gu)), iv = int(std::floor(gv));
        const double fu = gu - iu, fv = gv - iv;
        auto g = [&](int a, int b) {
            return double(values_[size_t((b & (kSize - 1)) * kSize + (a & (kSize - 1)))]);
        };
        return (1 - fv) * ((1 - fu) * g(iu, iv) + fu * g(iu + 1, iv)) +
               fv * ((1 - fu) * g(iu, iv + 1) + fu * g(iu + 1, iv + 1));
    }

private:
    static constexpr int kSize = 1024;
    double cell_;
    std::vector<float> values_;
};

struct Pair {
    int width = 0, height = 0;
    size_t stride = 0;
    std::vector<uint8_t> left, right;
    std::vector<float> gt;            // GT disparity in the left image
    std::vector<uint8_t> occluded;    // 1 where the right camera cannot see the left pixel
};

// Area-sampled pixel: mean of the scene radiance over the pixel footprint (4x4 samples),
// which is how the right image is "resampled from a high-res texture".
template <typename Radiance>
uint8_t area_sample(const Radiance& radiance, int x, int y) {
    double sum = 0;
    for (int sy = 0; sy < 4; ++sy)
        for (int sx = 0; sx < 4; ++sx) sum += radiance(x - 0.375 + sx * 0.25, y - 0.375 + sy * 0.25);
    return uint8_t(std::lround(std::clamp(sum / 16.0, 0.0, 255.0)));
}

// Fronto-parallel plane at disparity d: right(xr) = left(xr + d).
Pair make_plane(int width, int height, double d, size_t stride_pad = 0) {
    Pair p;
    p.width = width;
    p.height = height;
    p.stride = size_t(width) + stride_pad;
    p.left.assign(p.stride * height, 7);
    p.right.assign(p.stride * height, 7);
    p.gt.assign(size_t(width) * height, float(d));
    p.occluded.assign(size_t(width) * height, 0);
    const Texture tex(42, 1.3);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            p.left[y * p.stride + x] = area_sample([&](double u, double v) { return tex.at(u, v); }, x, y);
            p.right[y * p.stride + x] =
                area_sample([&](double u, double v) { return tex.at(u + d, v); }, x, y);
        }
    return p;
}

// Near box (disparity d_near) over [bx0, bx1) x [by0, by1) of the left image in front of
// a far plane (d_far). The far pixels just left of the box are hidden from the right camera.
Pair make_step(int width, int height, double d_far, double d_near, int bx0, int bx1, int by0,
               int by1) {
    Pair p;
    p.width = width;
    p.height = height;
    p.stride = size_t(width);
    p.left.resize(p.stride * height);
    p.right.resize(p.stride * height);
    p.gt.resize(size_t(width) * height);
    p.occluded.assign(size_t(width) * height, 0);
    const Texture far_tex(7, 1.3), near_tex(8, 1.3);
    auto in_box = [&](double u, double v) { return u >= bx0 - 0.5 && u < bx1 - 0.5 && v >= by0 - 0.5 && v < by1 - 0.5; };
    auto left_radiance = [&](double u, double v) {
        return in_box(u, v) ? near_tex.at(u, v) : far_tex.at(u, v);
    };
    auto right_radiance = [&](double u, double v) {  // u is a right-image column
        return in_box(u + d_near, v) ? near_tex.at(u + d_near, v) : far_tex.at(u + d_far, v);
    };
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            p.left[y * p.stride + x] = area_sample(left_radiance, x, y);
            p.right[y * p.stride + x] = area_sample(right_radiance, x, y);
            const bool near = in_box(x, y);
            p.gt[size_t(y) * width + x] = float(near ? d_near : d_far);
            p.occluded[size_t(y) * width + x] = !near && in_box(x - d_far + d_near, y);
        }
    return p;
}

SgmParams test_params() {
    SgmParams p;
    p.num_disparities = 64;
    return p;
}

std::vector<float> run_sgm(const Pair& pair, const SgmParams& params,
                           std::vector<float>* confidence = nullptr, SgmIsa* isa = nullptr) {
    SgmMatcher matcher(params);
    if (isa) matcher.set_isa(*isa);
    std::vector<float> disparity(size_t(pair.width) * pair.height, -1.0f);
    if (confidence) confidence->assign(disparity.size(), -1.0f);
    matcher.match(pair.left.data(), pair.stride, pair.right.data(), pair.stride, pair.width,
                  pair.height, disparity.data(), pair.width,
                  confidence ? confidence->data() : nullptr, pair.width);
    return disparity;
}

struct Score {
    size_t evaluated = 0, valid = 0, bad = 0;
    double max_error = 0, sum_error = 0;
    double density() const { return evaluated ? double(valid) / evaluated : 0; }
};

// Scores the pixels for which `include(x, y)` holds.
Score score(const Pair& pair, const std::vector<float>& disp, double bad_threshold,
            const std::function<bool(int, int)>& include) {
    Score s;
    for (int y = 0; y < pair.height; ++y)
        for (int x = 0; x < pair.width; ++x) {
            if (!include(x, y)) continue;
            ++s.evaluated;
            const float d = disp[size_t(y) * pair.width + x];
            if (d == 0.0f) continue;
            ++s.valid;
            const double e = std::fabs(d - pair.gt[size_t(y) * pair.width + x]);
            s.max_error = std::max(s.max_error, e);
            s.sum_error += e;
            s.bad += e > bad_threshold;
        }
    return s;
}

// Interior pixels right of the left strip, away from the census/image border.
std::function<bool(int, int)> interior(const Pair& pair, int strip) {
    return [&pair, strip](int x, int y) {
        return x >= strip + 4 && x < pair.width - 4 && y >= 4 && y < pair.height - 4;
    };
}


// The census descriptor of every pixel, written out directly: bit n is set when
// neighbour n of the cw x ch window (raster order, centre skipped, borders
// replicated) is darker than the centre.
std::vector<uint64_t> naive_census(const uint8_t* image, size_t stride, int width, int height,
                                   int cw, int ch) {
    std::vector<uint64_t> census(size_t(width) * height, 0);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            const int c = image[y * stride + x];
            int n = 0;
            for (int wy = -ch / 2; wy <= ch / 2; ++wy)
                for (int wx = -cw / 2; wx <= cw / 2; ++wx) {
                    if (wx == 0 && wy == 0) continue;
                    const int sx = std::clamp(x + wx, 0, width - 1);
                    const int sy = std::clamp(y + wy, 0, height - 1);
                    if (image[sy * stride + sx] < c) census[size_t(y) * width + x] |= uint64_t(1) << n;
                    ++n;
                }
        }
    return census;
}

// The Birchfield–Tomasi dissimilarity of left pixel (x, y) and right pixel (xr, y): the
// distance of each to the interval its counterpart spans with its half-pixel
// interpolants (rounded up), the smaller of the two.
int naive_bt(const Pair& pair, int x, int xr, int y) {
    auto interval = [&](const std::vector<uint8_t>& image, int u, int& lo, int& hi) {
        const uint8_t* row = &image[size_t(y) * pair.stride];
        const int c = row[u];
        const int l = (c + row[std::max(0, u - 1)] + 1) / 2;
        const int r = (c + row[std::min(pair.width - 1, u + 1)] + 1) / 2;
        lo = std::min({c, l, r});
        hi = std::max({c, l, r});
    };
    int lmin, lmax, rmin, rmax;
    interval(pair.left, x, lmin, lmax);
    interval(pair.right, xr, rmin, rmax);
    const int il = pair.left[size_t(y) * pair.stride + x], ir = pair.right[size_t(y) * pair.stride + xr];
    return std::min(std::max({0, il - rmax, rmin - il}), std::max({0, ir - lmax, lmin - ir}));
}

// Semi-Global Matching as sgm.hpp defines it, written as plainly as possible (one path
// at a time over whole-stripe arrays of ints): the reference the optimised matcher
// must reproduce bit for bit with the median and the segment filter off. What it
// spells out: the cost C = min(63, Hamming + floor(BT · round(16 · bt_weight) / 16))
// (63 where the right pixel lies outside),
// L = C + min(L'(d), L'(d ± 1) + P1, P2) with L' = L - min L and L' = 0 before the
// first pixel of a path, S = sum of the L' (3 and 5 paths: min(255, S), 255 = no winner),
// each stripe swept from kSgmWarmupRows outside it and from kSgmWarmupCols left of
// the first full-range column, the first minimum as the winner, the uniqueness test
// against the lowest S with |d - best| > 1, the left-right check against the right
// image's first minimum along x, the equiangular sub-pixel fit.
std::vector<float> reference_sgm(const Pair& pair, const SgmParams& p, std::vector<float>& conf) {
    const int W = pair.width, H = pair.height, D = p.num_disparities, min_d = p.min_disparity;
    const bool bytes_sum = p.paths == 3 || p.paths == 5;
    constexpr uint16_t kNone = 0xFFFF;
    const auto left = naive_census(pair.left.data(), pair.stride, W, H, p.census_width, p.census_height);
    const auto right = naive_census(pair.right.data(), pair.stride, W, H, p.census_width, p.census_height);
    auto grey = [&](int x, int y) { return int(pair.left[y * pair.stride + x]); };
    const int x_begin = p.match_left_strip ? 0 : std::clamp(min_d + D - 1 - kSgmWarmupCols, 0, W);
    const int bt_q = int(std::lround(p.bt_weight * 16.0f));

    // Directions (dx, dy): the predecessor of (x, y) is (x - dx, y - dy).
    std::vector<std::pair<int, int>> dirs = {{1, 0}, {-1, 0}, {0, 1}};
    if (p.paths == 4) dirs.push_back({0, -1});
    if (p.paths >= 5) dirs.insert(dirs.end(), {{1, 1}, {-1, 1}});
    if (p.paths >= 8) dirs.insert(dirs.end(), {{0, -1}, {1, -1}, {-1, -1}});
    if (p.paths == 16)
        dirs.insert(dirs.end(), {{2, 1}, {-2, 1}, {1, 2}, {-1, 2}, {2, -1}, {-2, -1}, {1, -2}, {-1, -2}});

    std::vector<float> disparity(size_t(W) * H, 0.0f);
    conf.assign(size_t(W) * H, 0.0f);
    const int stripes = std::max(1, (H + kSgmStripeRows / 2) / kSgmStripeRows);
    for (int stripe = 0; stripe < stripes; ++stripe) {
        const int out_begin = stripe * H / stripes, out_end = (stripe + 1) * H / stripes;
        const int y0 = std::max(0, out_begin - kSgmWarmupRows), y1 = std::min(H, out_end + kSgmWarmupRows);
        const int rows = y1 - y0;
        auto at = [&](int x, int y) { return (size_t(y - y0) * W + x) * D; };
        std::vector<int> sum(size_t(rows) * W * D, 0), path(sum.size(), 0);
        for (const auto& [dx, dy] : dirs) {
            const int ys = dy >= 0 ? 1 : -1, xs = dx >= 0 ? 1 : -1;
            for (int y = ys > 0 ? y0 : y1 - 1; y >= y0 && y < y1; y += ys)
                for (int x = xs > 0 ? x_begin : W - 1; x >= x_begin && x < W; x += xs) {
                    const int px = x - dx, py = y - dy;
                    const bool inside = px >= x_begin && px < W && py >= y0 && py < y1;
                    int p2 = p.p2;
                    if (p.p2_adaptive && inside)
                        p2 = std::max(p.p1, p.p2 * 32 / (32 + std::abs(grey(x, y) - grey(px, py))));
                    int* l = &path[at(x, y)];
                    for (int d = 0; d < D; ++d) {
                        const int xr = x - min_d - d;
                        int c = kSgmMaxCost;
                        if (xr >= 0) {
                            c = __builtin_popcountll(left[size_t(y) * W + x] ^ right[size_t(y) * W + xr]);
                            if (bt_q > 0) c += std::min(255, naive_bt(pair, x, xr, y) * bt_q / 16);
                            c = std::min(c, kSgmMaxCost);
                        }
                        int jump = 0;  // L' = 0 before the first pixel
                        if (inside) {
                            const int* q = &path[at(px, py)];
                            jump = std::min(q[d], p2);
                            if (d > 0) jump = std::min(jump, q[d - 1] + p.p1);
                            if (d + 1 < D) jump = std::min(jump, q[d + 1] + p.p1);
                        }
                        l[d] = c + jump;
                    }
                    const int lowest = *std::min_element(l, l + D);
                    for (int d = 0; d < D; ++d) l[d] -= lowest;  // L'
                }
            for (int y = y0; y < y1; ++y)
                for (int x = x_begin; x < W; ++x)
                    for (int d = 0; d < D; ++d) sum[at(x, y) + d] += path[at(x, y) + d];
        }
        if (bytes_sum)
            for (int& s : sum) s = std::min(s, 255);

        for (int y = out_begin; y < out_end; ++y) {
            // Right image: pixel xr takes the first minimum over the left pixels x = xr + min_d + i.
            std::vector<int> right_arg(W, 0);
            for (int xr = 0; xr < W; ++xr) {
                int lowest = bytes_sum ? 255 : 0x7FFF;
                for (int i = 0; i < D; ++i) {
                    const int x = xr + min_d + i;
                    if (x < x_begin || x >= W) continue;
                    if (sum[at(x, y) + i] < lowest) lowest = sum[at(x, y) + i], right_arg[xr] = i;
                }
            }
            for (int x = x_begin; x < W; ++x) {
                const int lanes = std::min(D, x - min_d + 1);
                if (lanes <= 0 || (lanes < D && !p.match_left_strip)) continue;
                const int* s = &sum[at(x, y)];
                const int best = int(std::min_element(s, s + lanes) - s);
                if (bytes_sum && s[best] == 255) continue;
                int second = kNone;
                for (int i = 0; i < lanes; ++i)
                    if (std::abs(i - best) > 1) second = std::min(second, s[i]);
                const float best_cost = float(s[best]), second_cost = float(second);
                if (p.uniqueness_ratio > 0.0f && second != kNone &&
                    best_cost > (1.0f - p.uniqueness_ratio) * second_cost)
                    continue;
                if (p.lr_check && std::abs(right_arg[x - min_d - best] - best) > p.lr_max_diff) continue;
                float d = float(min_d + best);
                if (p.subpixel && best > 0 && best < lanes - 1) {
                    const int slope = std::max(s[best - 1], s[best + 1]) - s[best];
                    if (slope > 0) d += 0.5f * float(s[best - 1] - s[best + 1]) / float(slope);
                }
                disparity[size_t(y) * W + x] = std::max(d, 0.0625f);
                conf[size_t(y) * W + x] = second_cost > 0.0f && second != kNone
                                              ? std::clamp(1.0f - best_cost / second_cost, 0.0f, 1.0f)
                                              : 1.0f;
            }
        }
    }
    return disparity;
}

}  // namespace

// ---------------------------------------------------------------------------

TEST(Census, MatchesNaiveReferenceOnOddSizesAndStrides) {
    std::vector<SgmIsa> isas = {SgmIsa::kPortable};
    if (sgm_avx2_supported()) isas.push_back(SgmIsa::kAvx2);
    if (sgm_avx512_supported()) isas.push_back(SgmIsa::kAvx512);
    // 37: narrower than one vector of every instruction set; 133: whole vectors and a tail.
    for (const int width : {37, 133}) {
        const int height = 23;
        const size_t stride = size_t(width) + 4;
        Rng rng(3);
        std::vector<uint8_t> image(stride * height);
        for (auto& v : image) v = uint8_t(rng.uniform_int(0, 255));
        for (SgmIsa isa : isas)
            for (int cw : {5, 7, 9})
                for (int ch : {5, 7}) {
                    const int bytes = (cw * ch - 1 + 7) / 8;
                    for (bool reverse : {false, true}) {
                        const size_t row_len = width + 5, plane_size = row_len * height + 3;
                        std::vector<uint8_t> planes(plane_size * bytes, 0xAB);
                        census_byte_planes(image.data(), stride, width, height, cw, ch, 0, height,
                                           reverse, row_len, planes.data(), plane_size, isa);
                        for (int y = 0; y < height; ++y)
                            for (int x = 0; x < width; ++x) {
                                uint64_t expected = 0;
                                int n = 0;
                                const int c = image[y * stride + x];
                                for (int wy = -ch / 2; wy <= ch / 2; ++wy)
                                    for (int wx = -cw / 2; wx <= cw / 2; ++wx) {
                                        if (wx == 0 && wy == 0) continue;
                                        const int sx = std::clamp(x + wx, 0, width - 1);
                                        const int sy = std::clamp(y + wy, 0, height - 1);
                                        if (image[sy * stride + sx] < c) expected |= uint64_t(1) << n;
                                        ++n;
                                    }
                                uint64_t got = 0;
                                const int col = reverse ? width - 1 - x : x;
                                for (int k = 0; k < bytes; ++k)
                                    got |= uint64_t(planes[k * plane_size + y * row_len + col]) << (8 * k);
                                ASSERT_EQ(got, expected) << "isa " << int(isa) << " width " << width
                                                         << " " << cw << "x" << ch << " at " << x
                                                         << "," << y << (reverse ? " reversed" : "");
                            }
                    }
                }
    }
}

std::vector<SgmIsa> supported_isas() {
    std::vector<SgmIsa> isas = {SgmIsa::kPortable};
    if (sgm_avx2_supported()) isas.push_back(SgmIsa::kAvx2);
    if (sgm_avx512_supported()) isas.push_back(SgmIsa::kAvx512);
    return isas;
}

// The cost stage on its own: every instruction set's kernel against the formula, for
// each census size and padded disparity count, with and without the BT term, from the
// first column or a later one, on random descriptors and grey values. (The AVX2 kernel
// splits the right rows into nibbles first: the row lengths here leave partial vectors.)
TEST(SgmStages, CostRowMatchesThePlainCost) {
    const int width = 45;
    Rng rng(21);
    for (SgmIsa isa : supported_isas())
        for (const auto& [cw, ch] : std::vector<std::pair<int, int>>{{5, 5}, {7, 5}, {7, 7}, {9, 7}})
            for (int padded_d : {64, 128, 192, 256})
                for (const auto& [x_begin, min_d] : std::vector<std::pair<int, int>>{{2, 3}, {0, 0}})
                for (int bt_q : {0, 8, 40}) {
                    const int bytes = (cw * ch - 1 + 7) / 8;
                    const int last_bits = cw * ch - 1 - 8 * (bytes - 1);  // of the last byte
                    const size_t right_w = size_t(width + min_d + padded_d + 32);
                    std::vector<std::vector<uint8_t>> left(bytes, std::vector<uint8_t>(width)),
                        right(bytes, std::vector<uint8_t>(right_w));
                    for (int k = 0; k < bytes; ++k) {
                        const int mask = k + 1 < bytes ? 0xFF : (1 << last_bits) - 1;
                        for (auto& v : left[k]) v = uint8_t(rng.uniform_int(0, 255) & mask);
                        for (auto& v : right[k]) v = uint8_t(rng.uniform_int(0, 255) & mask);
                    }
                    auto grey = [&](size_t n) {
                        std::vector<uint8_t> v(n);
                        for (auto& g : v) g = uint8_t(rng.uniform_int(0, 255));
                        return v;
                    };
                    const auto lg = grey(width), lmin = grey(width), lmax = grey(width);
                    const auto rg = grey(right_w), rmin = grey(right_w), rmax = grey(right_w);
                    std::vector<const uint8_t*> lp, rp;
                    for (int k = 0; k < bytes; ++k) lp.push_back(left[k].data()), rp.push_back(right[k].data());
                    std::vector<uint8_t> cost(size_t(width) * padded_d, 0xAB);
                    std::vector<uint8_t> nibbles(cost_row_nibble_bytes(bytes, width, padded_d));
                    const CostRowArgs a{lp.data(), rp.data(), bytes, lg.data(), lmin.data(), lmax.data(),
                                        rg.data(), rmin.data(), rmax.data(), bt_q, x_begin, width, min_d,
                                        padded_d, cost.data(), nibbles.data()};
                    sgm_kernels(isa).cost_row(a);
                    for (int x = 0; x < width; ++x)
                        for (int i = 0; i < padded_d; ++i) {
                            int expected = 0xAB;  // columns left of x_begin are not written
                            if (x >= x_begin) {
                                const int j = width - 1 - x + min_d + i;
                                int c = 0;
                                for (int k = 0; k < bytes; ++k) c += __builtin_popcount(unsigned(left[k][x] ^ right[k][j]));
                                const int bt = std::min(std::max({0, lg[x] - rmax[j], rmin[j] - lg[x]}),
                                                        std::max({0, rg[j] - lmax[x], lmin[x] - rg[j]}));
                                if (bt_q > 0) c += std::min(255, bt * bt_q / 16);
                                expected = std::min(c, kSgmMaxCost);
                            }
                            ASSERT_EQ(int(cost[size_t(x) * padded_d + i]), expected)
                                << "isa " << int(isa) << " census " << cw << "x" << ch << " Dp " << padded_d
                                << " x_begin " << x_begin << " min_d " << min_d << " bt " << bt_q << " at x " << x
                                << " lane " << i;
                        }
                }
}

// The adaptive P2 on its own: max(P1, floor(P2·32 / (32 + |ΔI|))) for every gradient.
TEST(SgmStages, AdaptiveP2MatchesTheIntegerFormula) {
    std::vector<uint8_t> grey(256 * 3), pred(grey.size());
    for (size_t i = 0; i < grey.size(); ++i) grey[i] = uint8_t(i % 256), pred[i] = uint8_t((i * 7 / 3) % 256);
    for (SgmIsa isa : supported_isas())
        for (const auto& [p1, p2] : std::vector<std::pair<int, int>>{{1, 1}, {11, 110}, {7, 192}, {192, 192}}) {
            std::vector<uint8_t> out(grey.size());
            sgm_kernels(isa).adaptive_p2_row(grey.data(), pred.data(), int(grey.size()), p1, p2, out.data());
            for (size_t i = 0; i < grey.size(); ++i)
                ASSERT_EQ(int(out[i]), std::max(p1, p2 * 32 / (32 + std::abs(grey[i] - pred[i]))))
                    << "isa " << int(isa) << " P1 " << p1 << " P2 " << p2 << " at " << i;
        }
}

// The finish stage on its own: uniqueness, left-right check, sub-pixel fit and the
// confidence of random WTA outcomes, against the scalar definition of reference_sgm.
TEST(SgmStages, FinishRowMatchesThePlainDefinition) {
    const int width = 75, padded_w = 80, D = 32;  // padded_w: finish_row's blocks of 16
    Rng rng(23);
    for (SgmIsa isa : supported_isas())
        for (int round = 0; round < 40; ++round) {
            const int min_d = round % 3 == 0 ? 0 : 5;
            const float ratio = round % 4 == 0 ? 0.0f : 0.1f;
            const bool lr_check = round % 5 != 0, subpixel = round % 7 != 0;
            std::vector<int16_t> best(padded_w, -1), right_best(padded_w, 0);
            std::vector<uint16_t> best_cost(padded_w), second(padded_w), below(padded_w), above(padded_w);
            for (int x = 0; x < width; ++x) {
                const int lanes = std::min(D, x - min_d + 1);
                best[x] = lanes > 0 && rng.uniform(0.0, 1.0) < 0.9 ? int16_t(rng.uniform_int(0, lanes - 1)) : -1;
                best_cost[x] = uint16_t(rng.uniform_int(0, 400));
                second[x] = rng.uniform(0.0, 1.0) < 0.1 ? kNoSecond : uint16_t(best_cost[x] + rng.uniform_int(0, 60));
                below[x] = uint16_t(best_cost[x] + rng.uniform_int(0, 30));
                above[x] = rng.uniform(0.0, 1.0) < 0.1 ? best_cost[x] : uint16_t(best_cost[x] + rng.uniform_int(0, 30));
                right_best[x] = int16_t(std::max(0, best[x] + int(rng.uniform_int(-3, 3))));
            }
            std::vector<float> disparity(width, -1.0f), confidence(width, -1.0f);
            const FinishRow a{best.data(), best_cost.data(), second.data(), below.data(), above.data(),
                              right_best.data(), width, min_d, D, ratio, lr_check, 2, subpixel,
                              disparity.data(), confidence.data()};
            sgm_kernels(isa).finish_row(a);
            for (int x = 0; x < width; ++x) {
                const int i = best[x];
                const bool has_second = second[x] != kNoSecond;
                bool valid = i >= 0;
                if (ratio > 0.0f && has_second && float(best_cost[x]) > (1.0f - ratio) * float(second[x]))
                    valid = false;
                if (lr_check && std::abs(right_best[x] - i) > 2) valid = false;
                float d = float(min_d + i);
                const int lanes = std::min(D, x - min_d + 1);
                const int slope = std::max(below[x], above[x]) - best_cost[x];
                if (subpixel && i > 0 && i < lanes - 1 && slope > 0)
                    d += 0.5f * float(below[x] - above[x]) / float(slope);
                const float expected = valid ? std::max(d, 0.0625f) : 0.0f;
                const float expected_conf =
                    !valid ? 0.0f
                    : has_second && second[x] > 0 ? std::clamp(1.0f - float(best_cost[x]) / float(second[x]), 0.0f, 1.0f)
                                                 : 1.0f;
                ASSERT_EQ(std::memcmp(&disparity[x], &expected, sizeof(float)), 0)
                    << "isa " << int(isa) << " round " << round << " x " << x << ": " << disparity[x] << " vs " << expected;
                ASSERT_EQ(std::memcmp(&confidence[x], &expected_conf, sizeof(float)), 0)
                    << "isa " << int(isa) << " round " << round << " x " << x;
            }
        }
}

TEST(Sgm, MatchesThePlainReferenceBitForBit) {
    std::vector<SgmIsa> isas = {SgmIsa::kPortable};
    if (sgm_avx2_supported()) isas.push_back(SgmIsa::kAvx2);
    if (sgm_avx512_supported()) isas.push_back(SgmIsa::kAvx512);
    // 70 rows: one stripe; 250 rows: two, so the stripe seams are covered too.
    for (const int height : {70, 250}) {
        const Pair pair = make_step(120, height, 6.5, 21.25, 60, 100, 15, height - 15);
        for (int paths : {3, 4, 5, 8, 16}) {
            std::vector<SgmParams> variants(3, test_params());
            for (auto& v : variants) {
                v.paths = paths;
                v.median3 = false;
                v.segment_min_size = 0;
            }
            variants[0].num_disparities = 32;
            variants[1].num_disparities = 48;  // padded lanes
            variants[1].min_disparity = 3;
            variants[1].match_left_strip = true;
            variants[1].census_width = 7;
            variants[1].census_height = 5;
            variants[1].bt_weight = 0.75f;
            variants[2].num_disparities = 32;
            variants[2].p2_adaptive = false;
            variants[2].uniqueness_ratio = 0.15f;
            variants[2].lr_max_diff = 0;
            variants[2].subpixel = false;
            for (size_t v = 0; v < variants.size(); ++v) {
                std::vector<float> conf_ref;
                const auto expected = reference_sgm(pair, variants[v], conf_ref);
                size_t valid = 0;
                for (float d : expected) valid += d != 0.0f;
                ASSERT_GT(valid, expected.size() / 2) << "the reference itself matches too little";
                for (SgmIsa isa : isas) {
                    for (bool with_confidence : {true, false}) {
                        std::vector<float> conf;
                        const auto got = run_sgm(pair, variants[v], with_confidence ? &conf : nullptr, &isa);
                        size_t differ = 0, first = got.size();
                        for (size_t i = 0; i < got.size(); ++i)
                            if (std::memcmp(&got[i], &expected[i], sizeof(float)) != 0 ||
                                (with_confidence && std::memcmp(&conf[i], &conf_ref[i], sizeof(float)) != 0)) {
                                ++differ;
                                first = std::min(first, i);
                            }
                        ASSERT_EQ(differ, 0u)
                            << "paths " << paths << " variant " << v << " isa " << int(isa) << " height "
                            << height << (with_confidence ? "" : " without confidence") << ": first at x "
                            << first % pair.width << " y " << first / pair.width << ": "
                            << got[first] << " vs " << expected[first];
                    }
                }
            }
        }
    }
}

TEST(Sgm, MedianMatchesNaiveReference) {
    // Random values with random holes (every count of valid pixels per window occurs),
    // against sorting each window's valid values.
    std::vector<SgmIsa> isas = {SgmIsa::kPortable};
    if (sgm_avx2_supported()) isas.push_back(SgmIsa::kAvx2);
    if (sgm_avx512_supported()) isas.push_back(SgmIsa::kAvx512);
    const int width = 83, height = 29;
    Rng rng(5);
    std::vector<float> image(size_t(width) * height);
    for (auto& v : image) v = rng.uniform(0.0, 1.0) < 0.4 ? 0.0f : float(rng.uniform_int(1, 40)) * 0.25f;
    std::vector<float> expected(image.size(), 0.0f);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            std::vector<float> window;
            for (int wy = std::max(0, y - 1); wy <= std::min(height - 1, y + 1); ++wy)
                for (int wx = std::max(0, x - 1); wx <= std::min(width - 1, x + 1); ++wx)
                    if (image[size_t(wy) * width + wx] != 0.0f) window.push_back(image[size_t(wy) * width + wx]);
            std::sort(window.begin(), window.end());
            const bool valid = image[size_t(y) * width + x] != 0.0f;
            if (valid || int(window.size()) >= kMedianFillCount)
                expected[size_t(y) * width + x] = window[window.size() / 2];
        }
    for (SgmIsa isa : isas) {
        const std::vector<float> got = median3_filter(image, width, height, isa);
        EXPECT_EQ(std::memcmp(got.data(), expected.data(), got.size() * sizeof(float)), 0)
            << "isa " << int(isa);
    }
}

TEST(Sgm, MedianFillsPinholesButNotWiderHoles) {
    std::vector<SgmIsa> isas = {SgmIsa::kPortable};
    if (sgm_avx2_supported()) isas.push_back(SgmIsa::kAvx2);
    if (sgm_avx512_supported()) isas.push_back(SgmIsa::kAvx512);
    const int width = 37, height = 12;  // not a multiple of any vector width
    std::vector<float> image(size_t(width) * height, 0.0f);
    auto at = [&](std::vector<float>& im, int x, int y) -> float& { return im[size_t(y) * width + x]; };
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) at(image, x, y) = 20.0f + float((x * 7 + y * 3) % 5);
    at(image, 5, 5) = 0.0f;                               // a pinhole: 8 valid neighbours
    for (int y = 0; y < height; ++y)                      // a 3-column hole: 3 valid at most
        for (int x = 20; x < 23; ++x) at(image, x, y) = 0.0f;
    at(image, 10, 3) = 90.0f;                             // an outlier among valid pixels
    for (SgmIsa isa : isas) {
        SCOPED_TRACE("isa " + std::to_string(int(isa)));
        std::vector<float> out = median3_filter(image, width, height, isa);
        EXPECT_GT(at(out, 5, 5), 0.0f) << "pinhole not filled";
        // The median of its valid window: the 8 neighbours' 5th smallest (upper median).
        std::vector<float> window;
        for (int y = 4; y <= 6; ++y)
            for (int x = 4; x <= 6; ++x)
                if (x != 5 || y != 5) window.push_back(at(image, x, y));
        std::sort(window.begin(), window.end());
        EXPECT_EQ(at(out, 5, 5), window[4]);
        for (int y = 0; y < height; ++y)
            for (int x = 20; x < 23; ++x) EXPECT_EQ(at(out, x, y), 0.0f) << x << "," << y;
        EXPECT_LT(at(out, 10, 3), 30.0f) << "outlier survived the median";
        for (size_t i = 0; i < out.size(); ++i) {
            if (image[i] == 0.0f) continue;
            EXPECT_GT(out[i], 0.0f) << "a valid pixel became invalid";
        }
    }
}

TEST(Sgm, IntegerShiftPlaneIsExactAndDense) {
    const Pair pair = make_plane(211, 97, 23.0, 5);
    const SgmParams params = test_params();
    const auto disp = run_sgm(pair, params);
    const Score s = score(pair, disp, 0.25, interior(pair, params.num_disparities - 1));
    EXPECT_GT(s.density(), 0.95);
    EXPECT_LE(s.max_error, 0.25);
}

TEST(Sgm, FractionalShiftPlaneWithinQuarterPixel) {
    for (double d : {17.25, 30.5, 41.625}) {
        const Pair pair = make_plane(203, 91, d);
        const SgmParams params = test_params();
        const auto disp = run_sgm(pair, params);
        const Score s = score(pair, disp, 0.25, interior(pair, params.num_disparities - 1));
        // Sub-pixel SGM is not exact per pixel: the mean error stays under 0.25 px and
        // almost no pixel is off by more than half a pixel.
        const Score coarse = score(pair, disp, 0.5, interior(pair, params.num_disparities - 1));
        EXPECT_GT(s.density(), 0.95) << "d = " << d;
        EXPECT_LT(s.sum_error / s.valid, 0.25) << "d = " << d;
        EXPECT_LT(double(coarse.bad) / coarse.valid, 0.03) << "d = " << d;
    }
}

TEST(Sgm, StepKeepsEdgesAndInvalidatesOcclusions) {
    const int strip = 63;
    const Pair pair = make_step(240, 130, 20.0, 44.0, 120, 200, 30, 100);
    for (int paths : {3, 5, 8}) {
        SCOPED_TRACE("paths " + std::to_string(paths));
        SgmParams params = test_params();
        params.paths = paths;
        const auto disp = run_sgm(pair, params);
        // Away (3 px) from the box edges and the occluded band.
        auto near_edge = [&](int x, int y) {
            for (int dy = -3; dy <= 3; ++dy)
                for (int dx = -3; dx <= 3; ++dx) {
                    const int xx = std::clamp(x + dx, 0, pair.width - 1);
                    const int yy = std::clamp(y + dy, 0, pair.height - 1);
                    if (pair.gt[yy * pair.width + xx] != pair.gt[y * pair.width + x] ||
                        pair.occluded[yy * pair.width + xx])
                        return true;
                }
            return false;
        };
        const auto inside = interior(pair, strip);
        const Score s = score(pair, disp, 0.25, [&](int x, int y) { return inside(x, y) && !near_edge(x, y); });
        EXPECT_GT(s.density(), 0.95);
        EXPECT_LE(s.max_error, 0.25);
        // Occluded pixels (2 px margin for the edge) and the left strip are invalid.
        size_t occluded = 0, occluded_valid = 0;
        for (int y = 4; y < pair.height - 4; ++y)
            for (int x = 0; x < pair.width; ++x) {
                const float d = disp[y * pair.width + x];
                if (x < strip) {
                    EXPECT_EQ(d, 0.0f) << "left strip " << x << "," << y;
                }
                const bool deep_occluded = pair.occluded[y * pair.width + x] &&
                                           pair.occluded[y * pair.width + std::max(0, x - 2)] &&
                                           pair.occluded[y * pair.width + std::min(pair.width - 1, x + 2)];
                if (!deep_occluded) continue;
                ++occluded;
                occluded_valid += d != 0.0f;
            }
        ASSERT_GT(occluded, 1000u);
        EXPECT_LT(double(occluded_valid) / occluded, 0.05);
    }
}

TEST(Sgm, LeftStripMatchedWhenRequested) {
    const Pair pair = make_plane(160, 70, 12.0);
    SgmParams params = test_params();
    params.match_left_strip = true;
    const auto disp = run_sgm(pair, params);
    // The strip right of the disparity itself (x >= d + a few px) is matchable.
    const Score s = score(pair, disp, 0.25, [&](int x, int y) {
        return x >= 12 + 6 && x < params.num_disparities - 1 && y >= 4 && y < pair.height - 4;
    });
    EXPECT_GT(s.density(), 0.95);
    EXPECT_LE(s.max_error, 0.25);
}

TEST(Sgm, BitIdenticalForAnyThreadCount) {
    // 301 rows -> 3 stripes, so the thread pool really splits the work.
    const Pair pair = make_step(150, 301, 10.0, 30.0, 60, 120, 40, 260);
    for (int paths : {3, 5, 8}) {  // one sweep / two sweeps over a stored S
        SgmParams params = test_params();
        params.paths = paths;
        std::vector<float> conf1, conf2, conf3;
        params.threads = 1;
        const auto d1 = run_sgm(pair, params, &conf1);
        params.threads = 2;
        const auto d2 = run_sgm(pair, params, &conf2);
        params.threads = 3;
        const auto d3 = run_sgm(pair, params, &conf3);
        ASSERT_EQ(std::memcmp(d1.data(), d2.data(), d1.size() * sizeof(float)), 0) << paths;
        ASSERT_EQ(std::memcmp(d1.data(), d3.data(), d1.size() * sizeof(float)), 0) << paths;
        ASSERT_EQ(std::memcmp(conf1.data(), conf2.data(), conf1.size() * sizeof(float)), 0) << paths;
        ASSERT_EQ(std::memcmp(conf1.data(), conf3.data(), conf1.size() * sizeof(float)), 0) << paths;
    }
}

TEST(Sgm, PortableAvx2AndAvx512KernelsIdentical) {
    if (!sgm_avx2_supported()) GTEST_SKIP() << "CPU without AVX2";
    std::vector<SgmIsa> simd = {SgmIsa::kAvx2};
    if (sgm_avx512_supported()) simd.push_back(SgmIsa::kAvx512);
    const Pair pair = make_step(170, 131, 9.5, 27.25, 70, 130, 20, 100);
    // Cover padding lanes (48 -> 64, 80 -> 128), BT blend, 3/4/5/16 paths, min disparity,
    // left strip (partial WTA lanes), census sizes, the single sweeps as used.
    std::vector<SgmParams> variants(8, test_params());
    variants[1].num_disparities = 48;
    variants[1].bt_weight = 0.5f;
    variants[1].paths = 16;
    variants[2].paths = 4;
    variants[2].min_disparity = 5;
    variants[2].census_width = 5;
    variants[2].census_height = 5;
    variants[2].match_left_strip = true;
    variants[3].p2_adaptive = false;
    variants[3].uniqueness_ratio = 0.0f;
    variants[3].lr_check = false;
    variants[3].median3 = false;
    variants[3].segment_min_size = 0;
    variants[4].paths = 5;
    variants[4].num_disparities = 80;
    variants[4].census_width = 7;
    variants[4].bt_weight = 1.0f;
    variants[4].match_left_strip = true;
    variants[5].paths = 5;  // the single sweep as used: left strip skipped, 8-bit S
    variants[6].paths = 3;
    variants[7].paths = 3;
    variants[7].num_disparities = 48;
    variants[7].min_disparity = 2;
    variants[7].match_left_strip = true;
    for (size_t v = 0; v < variants.size(); ++v) {
        SgmIsa portable = SgmIsa::kPortable;
        std::vector<float> conf_p;
        const auto dp = run_sgm(pair, variants[v], &conf_p, &portable);
        for (SgmIsa isa : simd) {
            std::vector<float> conf_s;
            const auto ds = run_sgm(pair, variants[v], &conf_s, &isa);
            EXPECT_EQ(std::memcmp(dp.data(), ds.data(), dp.size() * sizeof(float)), 0)
                << "variant " << v << " isa " << int(isa);
            EXPECT_EQ(std::memcmp(conf_p.data(), conf_s.data(), conf_p.size() * sizeof(float)), 0)
                << "variant " << v << " isa " << int(isa);
            // Without a confidence output the single sweep decides uniqueness in its WTA.
            const auto dn = run_sgm(pair, variants[v], nullptr, &isa);
            EXPECT_EQ(std::memcmp(dp.data(), dn.data(), dp.size() * sizeof(float)), 0)
                << "variant " << v << " isa " << int(isa) << " without confidence";
        }
    }
    // AVX2 was compared; the AVX-512 kernels were not, and the run says so as a skip.
    if (!sgm_avx512_supported())
        GTEST_SKIP() << "CPU without AVX-512BW/BITALG/VBMI: the AVX-512 kernels were not compared";
}

TEST(Sgm, OptionsChangeTheResultAsDocumented) {
    const Pair pair = make_step(200, 110, 15.0, 35.0, 100, 170, 25, 85);
    SgmParams params = test_params();
    std::vector<float> conf;
    const auto base = run_sgm(pair, params, &conf);
    for (size_t i = 0; i < base.size(); ++i) {
        ASSERT_GE(conf[i], 0.0f);
        ASSERT_LE(conf[i], 1.0f);
        ASSERT_EQ(conf[i] == 0.0f && base[i] != 0.0f, false) << "valid pixel with zero confidence";
    }
    // Without LR check the occluded band is filled with (wrong) matches.
    params.lr_check = false;
    params.uniqueness_ratio = 0.0f;
    params.segment_min_size = 0;
    const auto no_lr = run_sgm(pair, params);
    size_t base_valid = 0, no_lr_valid = 0;
    for (size_t i = 0; i < base.size(); ++i)
        if (pair.occluded[i]) base_valid += base[i] != 0.0f, no_lr_valid += no_lr[i] != 0.0f;
    EXPECT_GT(no_lr_valid, base_valid + 100);
    // Without sub-pixel fit every disparity is an integer.
    params = test_params();
    params.subpixel = false;
    for (float d : run_sgm(pair, params)) ASSERT_EQ(d, std::round(d));
}

TEST(Sgm, SegmentFilterMatchesFloodFill) {
    // Random patches of near-constant disparity with holes: many segments of all sizes,
    // some spanning the seams of the three labelling bands (301 rows).
    const int width = 173, height = 301;
    Rng rng(11);
    std::vector<float> image(size_t(width) * height);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            const int patch = (x / 9) * 7 + (y / 13) * 3 + ((x + y) / 23);
            const double base = double(patch % 5) * 1.5 + 1.0;
            image[size_t(y) * width + x] =
                rng.uniform(0.0, 1.0) < 0.15 ? 0.0f : float(base + rng.uniform(0.0, 0.9));
        }
    const int min_size = 40;
    const float max_diff = 1.0f;
    // Reference: breadth-first flood fill of each 4-connected segment.
    std::vector<float> expected = image;
    std::vector<int> segment(image.size(), -1);
    size_t removed = 0, segments = 0;
    for (size_t start = 0; start < image.size(); ++start) {
        if (image[start] == 0.0f || segment[start] >= 0) continue;
        std::vector<size_t> members = {start};
        segment[start] = int(segments);
        for (size_t k = 0; k < members.size(); ++k) {
            const int x = int(members[k] % width), y = int(members[k] / width);
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int j = 0; j < 4; ++j) {
                if (nx[j] < 0 || nx[j] >= width || ny[j] < 0 || ny[j] >= height) continue;
                const size_t q = size_t(ny[j]) * width + nx[j];
                if (image[q] == 0.0f || segment[q] >= 0 ||
                    std::fabs(image[q] - image[members[k]]) > max_diff)
                    continue;
                segment[q] = int(segments);
                members.push_back(q);
            }
        }
        ++segments;
        if (int(members.size()) >= min_size) continue;
        for (size_t q : members) expected[q] = 0.0f;
        removed += members.size();
    }
    ASSERT_GT(segments, 100u);
    ASSERT_GT(removed, image.size() / 50);
    ASSERT_LT(removed, image.size() / 2);
    for (int threads : {1, 2, 3}) {
        std::vector<float> got = image;
        remove_small_segments(got, width, height, min_size, max_diff, threads);
        EXPECT_EQ(std::memcmp(got.data(), expected.data(), got.size() * sizeof(float)), 0)
            << threads << " threads";
    }
}

TEST(Sgm, SmallSegmentsRemoved) {
    // An 8x8 patch much nearer than the plane survives matching but not a 100 px filter.
    Pair pair = make_step(200, 100, 15.0, 40.0, 120, 128, 40, 48);
    SgmParams params = test_params();
    params.segment_min_size = 0;
    const auto kept = run_sgm(pair, params);
    params.segment_min_size = 100;
    const auto removed = run_sgm(pair, params);
    size_t near_kept = 0, near_removed = 0;
    for (size_t i = 0; i < kept.size(); ++i) {
        near_kept += kept[i] > 30.0f;
        near_removed += removed[i] > 30.0f;
    }
    EXPECT_GT(near_kept, 20u);
    EXPECT_EQ(near_removed, 0u);
}

// Each bad value must raise an Error whose message names the field.
TEST(Sgm, BadParametersNameTheField) {
    struct Case {
        const char* field;
        std::function<void(SgmParams&)> spoil;
    };
    const std::vector<Case> cases = {
        {"sgm.num_disparities", [](SgmParams& p) { p.num_disparities = 40; }},
        {"sgm.num_disparities", [](SgmParams& p) { p.num_disparities = 512; }},
        {"sgm.min_disparity", [](SgmParams& p) { p.min_disparity = -1; }},
        {"sgm.census_width", [](SgmParams& p) { p.census_width = 11; }},
        {"sgm.census_width", [](SgmParams& p) { p.census_width = 6; }},
        {"sgm.census_height", [](SgmParams& p) { p.census_height = 9; }},
        {"sgm.bt_weight", [](SgmParams& p) { p.bt_weight = -0.5f; }},
        {"sgm.bt_weight", [](SgmParams& p) { p.bt_weight = NAN; }},
        {"sgm.paths", [](SgmParams& p) { p.paths = 6; }},
        {"sgm.p1", [](SgmParams& p) { p.p1 = 0; }},
        {"sgm.p2", [](SgmParams& p) { p.p1 = 20, p.p2 = 10; }},
        {"sgm.p2", [](SgmParams& p) { p.p2 = 250; }},
        {"sgm.uniqueness_ratio", [](SgmParams& p) { p.uniqueness_ratio = 1.0f; }},
        {"sgm.lr_max_diff", [](SgmParams& p) { p.lr_max_diff = -1; }},
        {"sgm.segment_min_size", [](SgmParams& p) { p.segment_min_size = -3; }},
        {"sgm.segment_max_diff", [](SgmParams& p) { p.segment_max_diff = -1.0f; }},
        {"threads", [](SgmParams& p) { p.threads = 0; }},
    };
    for (const auto& c : cases) {
        SgmParams p;
        c.spoil(p);
        expect_error(kInvalidArgument, c.field, [&] { SgmMatcher matcher(p); });
    }
}

TEST(Sgm, BadBuffersAndSizes) {
    SgmMatcher matcher(test_params());
    std::vector<uint8_t> img(64 * 32, 100);
    std::vector<float> disp(64 * 32);
    expect_error(kInvalidArgument, "sgm.width", [&] {
        matcher.match(img.data(), 64, img.data(), 64, 0, 32, disp.data(), 64, nullptr, 0);
    });
    expect_error(kInvalidArgument, "sgm.height", [&] {
        matcher.match(img.data(), 64, img.data(), 64, 64, 0, disp.data(), 64, nullptr, 0);
    });
    expect_error(kNullPointer, "left image", [&] {
        matcher.match(nullptr, 64, img.data(), 64, 64, 32, disp.data(), 64, nullptr, 0);
    });
    expect_error(kNullPointer, "right image", [&] {
        matcher.match(img.data(), 64, nullptr, 64, 64, 32, disp.data(), 64, nullptr, 0);
    });
    expect_error(kNullPointer, "disparity", [&] {
        matcher.match(img.data(), 64, img.data(), 64, 64, 32, nullptr, 64, nullptr, 0);
    });
    expect_error(kInvalidArgument, "left_stride", [&] {
        matcher.match(img.data(), 63, img.data(), 64, 64, 32, disp.data(), 64, nullptr, 0);
    });
    expect_error(kInvalidArgument, "right_stride", [&] {
        matcher.match(img.data(), 64, img.data(), 10, 64, 32, disp.data(), 64, nullptr, 0);
    });
    expect_error(kInvalidArgument, "disparity_stride", [&] {
        matcher.match(img.data(), 64, img.data(), 64, 64, 32, disp.data(), 32, nullptr, 0);
    });
    expect_error(kInvalidArgument, "confidence_stride", [&] {
        matcher.match(img.data(), 64, img.data(), 64, 64, 32, disp.data(), 64, disp.data(), 1);
    });
}

TEST(Sgm, WorkingMemoryBoundedAtVga) {
    SgmParams p;  // 128 disparities, 8 paths
    p.threads = 2;
    EXPECT_LT(sgm_working_bytes(p, 640, 480), size_t(100) << 20);
    const size_t two_threads = sgm_working_bytes(p, 640, 480);
    p.threads = 1;
    EXPECT_LT(sgm_working_bytes(p, 640, 480), two_threads);
}

TEST(SgbmOpenCv, ShiftedPlaneAllModes) {
    const Pair pair = make_plane(203, 91, 21.5);
    for (int mode = 0; mode <= 3; ++mode) {
        SgbmParams p;
        p.mode = mode;
        p.num_disparities = 64;
        std::vector<float> disp(size_t(pair.width) * pair.height, -1.0f);
        sgbm_match(pair.left.data(), pair.stride, pair.right.data(), pair.stride, pair.width,
                   pair.height, p, disp.data(), pair.width);
        const Score s = score(pair, disp, 0.5, interior(pair, p.num_disparities));
        EXPECT_GT(s.density(), 0.9) << "mode " << mode;
        EXPECT_LT(double(s.bad) / s.valid, 0.02) << "mode " << mode;
        for (int y = 0; y < pair.height; ++y)
            for (int x = 0; x < p.num_disparities - 1; ++x)
                ASSERT_EQ(disp[y * pair.width + x], 0.0f) << "left strip, mode " << mode;
    }
}

TEST(SgbmOpenCv, ImagesNarrowerThanTheDisparityRangeAreRejectedNotCrashed) {
    // OpenCV aborts the process (an exception from a destructor) or reads out of bounds when
    // the image has no column with the full range left of it; every width around the bound,
    // for every block size and mode, must either match or be refused with kInvalidArgument.
    for (const int min_disparity : {0, 16, 512})
        for (const int block_size : {1, 5, 11})
            for (int mode = 0; mode <= 3; mode += 3) {
                SgbmParams p;
                p.mode = mode;
                p.min_disparity = min_disparity;
                p.num_disparities = min_disparity == 512 ? 256 : 32;
                p.block_size = block_size;
                const int bound = p.min_disparity + p.num_disparities;
                for (int width = std::max(1, bound - 3); width <= bound + 3; ++width) {
                    std::vector<uint8_t> img(size_t(width) * 24);
                    for (size_t i = 0; i < img.size(); ++i) img[i] = uint8_t(i * 37 % 251);
                    std::vector<float> disp(img.size());
                    try {
                        sgbm_match(img.data(), width, img.data(), width, width, 24, p,
                                   disp.data(), width);
                        EXPECT_GT(width, bound);
                    } catch (const Error& e) {
                        EXPECT_EQ(e.status(), kInvalidArgument) << e.what();
                        EXPECT_LE(width, bound);
                        EXPECT_NE(std::string(e.what()).find("width"), std::string::npos);
                    }
                }
            }
}

TEST(SgbmOpenCv, BadParametersNameTheField) {
    std::vector<uint8_t> img(64 * 32, 100);
    std::vector<float> disp(64 * 32);
    SgbmParams p;
    p.num_disparities = 24;
    expect_error(kInvalidArgument, "sgbm.num_disparities",
                 [&] { sgbm_match(img.data(), 64, img.data(), 64, 64, 32, p, disp.data(), 64); });
    p = SgbmParams{};
    p.p2 = p.p1 - 1;
    EXPECT_THROW(sgbm_match(img.data(), 64, img.data(), 64, 64, 32, p, disp.data(), 64), Error);
    p = SgbmParams{};
    EXPECT_THROW(sgbm_match(nullptr, 64, img.data(), 64, 64, 32, p, disp.data(), 64), Error);
}
