// Semi-Global Matching; see sgm.hpp for the pipeline, cost scale, memory and the
// run-time choice between the portable and the AVX2 kernels.
#include "sgm.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <string>

#include "error.hpp"
#include "parallel.hpp"

namespace sgg::detail {
namespace {

#define SGG_AVX2 __attribute__((target("avx2")))

// Path rows keep 16 guard bytes of 0xFF on each side of the Dp lanes, so that the
// d-1 / d+1 neighbours of the first / last lane read 255 (and P1 + 255 saturates,
// never winning the min).
constexpr int kGuard = 16;
constexpr uint16_t kNoRightMatch = 0x7FFF;  // above any sum (16 x 255), signed-safe
constexpr uint16_t kNoSecond = 0xFFFF;

struct Direction {
    int dx, dy;  // the predecessor of (x, y) along the path is (x - dx, y - dy)
};

// Paths whose predecessor lies above (dy > 0) or in the same row run in the
// top-down sweep, the others (dy < 0) in the bottom-up sweep. 16 paths add the
// "knight" directions that Hirschmüller steps as one axis plus one diagonal step.
std::vector<Direction> path_directions(int paths) {
    std::vector<Direction> dirs = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    if (paths >= 8) dirs.insert(dirs.end(), {{1, 1}, {-1, 1}, {1, -1}, {-1, -1}});
    if (paths >= 16)
        dirs.insert(dirs.end(), {{2, 1}, {-2, 1}, {2, -1}, {-2, -1},
                                 {1, 2}, {-1, 2}, {1, -2}, {-1, -2}});
    return dirs;
}

int round_up(int v, int m) { return (v + m - 1) / m * m; }

int stripe_count(int height) {
    return std::max(1, (height + kSgmStripeRows / 2) / kSgmStripeRows);
}

// ---------------------------------------------------------------------------
// Kernels. Each exists as a portable loop and as an AVX2 function; both compute
// exactly the same integers.

struct CostRowArgs {
    const uint8_t* const* left_planes;   // per census byte: row of the left image
    const uint8_t* const* right_planes;  // per census byte: reversed row of the right
    int census_bytes;
    const uint8_t* left_grey;   // BT inputs (only read when bt_weight_q > 0)
    const uint8_t* left_min;
    const uint8_t* left_max;
    const uint8_t* right_grey;  // reversed like the planes
    const uint8_t* right_min;
    const uint8_t* right_max;
    int bt_weight_q;  // round(16 · bt_weight)
    int width, min_disparity, padded_d;
    uint8_t* cost;  // width x padded_d
};

inline int bt_dissimilarity(int il, int lmin, int lmax, int ir, int rmin, int rmax) {
    const int d_left = std::max({0, il - rmax, rmin - il});
    const int d_right = std::max({0, ir - lmax, lmin - ir});
    return std::min(d_left, d_right);
}

void cost_row_portable(const CostRowArgs& a) {
    for (int x = 0; x < a.width; ++x) {
        // Right pixel x - min_d - i sits at reversed index j0 + i.
        const int j0 = a.width - 1 - x + a.min_disparity;
        uint8_t* out = a.cost + size_t(x) * a.padded_d;
        for (int i = 0; i < a.padded_d; ++i) {
            int c = 0;
            for (int k = 0; k < a.census_bytes; ++k)
                c += __builtin_popcount(unsigned(a.left_planes[k][x] ^ a.right_planes[k][j0 + i]));
            if (a.bt_weight_q > 0) {
                const int bt = bt_dissimilarity(a.left_grey[x], a.left_min[x], a.left_max[x],
                                                a.right_grey[j0 + i], a.right_min[j0 + i],
                                                a.right_max[j0 + i]);
                c += std::min(255, (bt * a.bt_weight_q) >> 4);
            }
            out[i] = uint8_t(std::min(c, kSgmMaxCost));
        }
    }
}

SGG_AVX2 inline __m256i popcount_bytes(__m256i v) {
    const __m256i lut = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1,
                                         2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
    const __m256i nibble = _mm256_set1_epi8(0x0F);
    const __m256i lo = _mm256_and_si256(v, nibble);
    const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(v, 4), nibble);
    return _mm256_add_epi8(_mm256_shuffle_epi8(lut, lo), _mm256_shuffle_epi8(lut, hi));
}

SGG_AVX2 void cost_row_avx2(const CostRowArgs& a) {
    const __m256i max_cost = _mm256_set1_epi8(char(kSgmMaxCost));
    const __m256i weight = _mm256_set1_epi16(int16_t(a.bt_weight_q));
    const __m256i zero = _mm256_setzero_si256();
    for (int x = 0; x < a.width; ++x) {
        const int j0 = a.width - 1 - x + a.min_disparity;
        uint8_t* out = a.cost + size_t(x) * a.padded_d;
        __m256i left_bytes[8];
        for (int k = 0; k < a.census_bytes; ++k)
            left_bytes[k] = _mm256_set1_epi8(char(a.left_planes[k][x]));
        for (int i = 0; i < a.padded_d; i += 32) {
            __m256i c = zero;
            for (int k = 0; k < a.census_bytes; ++k) {
                const __m256i r = _mm256_loadu_si256((const __m256i*)(a.right_planes[k] + j0 + i));
                c = _mm256_add_epi8(c, popcount_bytes(_mm256_xor_si256(left_bytes[k], r)));
            }
            if (a.bt_weight_q > 0) {
                const __m256i il = _mm256_set1_epi8(char(a.left_grey[x]));
                const __m256i lmin = _mm256_set1_epi8(char(a.left_min[x]));
                const __m256i lmax = _mm256_set1_epi8(char(a.left_max[x]));
                const __m256i ir = _mm256_loadu_si256((const __m256i*)(a.right_grey + j0 + i));
                const __m256i rmin = _mm256_loadu_si256((const __m256i*)(a.right_min + j0 + i));
                const __m256i rmax = _mm256_loadu_si256((const __m256i*)(a.right_max + j0 + i));
                const __m256i d_left =
                    _mm256_max_epu8(_mm256_subs_epu8(il, rmax), _mm256_subs_epu8(rmin, il));
                const __m256i d_right =
                    _mm256_max_epu8(_mm256_subs_epu8(ir, lmax), _mm256_subs_epu8(lmin, ir));
                const __m256i bt = _mm256_min_epu8(d_left, d_right);
                const __m256i lo = _mm256_srli_epi16(
                    _mm256_mullo_epi16(_mm256_unpacklo_epi8(bt, zero), weight), 4);
                const __m256i hi = _mm256_srli_epi16(
                    _mm256_mullo_epi16(_mm256_unpackhi_epi8(bt, zero), weight), 4);
                c = _mm256_adds_epu8(c, _mm256_packus_epi16(lo, hi));
            }
            _mm256_storeu_si256((__m256i*)(out + i), _mm256_min_epu8(c, max_cost));
        }
    }
}

// One step of the path recursion at one pixel:
//   L(d) = C(d) + min(L'p(d), L'p(d-1) + P1, L'p(d+1) + P1, P2),  L' = L - min_d L,
// then S += L' (S = L' for the first path of a pixel, which saves zeroing S). `pred`
// points at lane 0 of the predecessor's L' (guards around it).
struct PathStep {
    const uint8_t* cost;
    const uint8_t* pred;
    uint8_t* out;
    uint16_t* sum;
    bool first_path;
};

void path_step_portable(const PathStep& s, int p1, int p2, int padded_d,
                        const uint8_t* pad_mask) {
    uint8_t lanes[256 + 32];
    int lowest = 255;
    for (int i = 0; i < padded_d; ++i) {
        const int from_prev = std::min({int(s.pred[i]), std::min(255, s.pred[i - 1] + p1),
                                        std::min(255, s.pred[i + 1] + p1), p2});
        lanes[i] = uint8_t(std::min(255, s.cost[i] + from_prev));
        lowest = std::min(lowest, int(lanes[i]));
    }
    for (int i = 0; i < padded_d; ++i) {
        s.out[i] = uint8_t((lanes[i] - lowest) | pad_mask[i]);
        s.sum[i] = uint16_t((s.first_path ? 0 : s.sum[i]) + s.out[i]);
    }
}

SGG_AVX2 inline int horizontal_min_u8(__m256i v) {
    __m128i m = _mm_min_epu8(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    m = _mm_min_epu8(m, _mm_srli_epi16(m, 8));
    m = _mm_minpos_epu16(_mm_and_si128(m, _mm_set1_epi16(0xFF)));
    return _mm_cvtsi128_si32(m) & 0xFFFF;
}

template <int kVectors>
SGG_AVX2 void path_step_avx2(const PathStep& s, int p1, int p2, const uint8_t* pad_mask) {
    const __m256i v_p1 = _mm256_set1_epi8(char(p1));
    const __m256i v_p2 = _mm256_set1_epi8(char(p2));
    __m256i lanes[kVectors];
    __m256i lowest = _mm256_set1_epi8(char(0xFF));
    for (int v = 0; v < kVectors; ++v) {
        const uint8_t* p = s.pred + 32 * v;
        const __m256i same = _mm256_loadu_si256((const __m256i*)p);
        const __m256i below = _mm256_adds_epu8(_mm256_loadu_si256((const __m256i*)(p - 1)), v_p1);
        const __m256i above = _mm256_adds_epu8(_mm256_loadu_si256((const __m256i*)(p + 1)), v_p1);
        const __m256i best = _mm256_min_epu8(_mm256_min_epu8(same, v_p2), _mm256_min_epu8(below, above));
        lanes[v] = _mm256_adds_epu8(_mm256_loadu_si256((const __m256i*)(s.cost + 32 * v)), best);
        lowest = _mm256_min_epu8(lowest, lanes[v]);
    }
    const __m256i m = _mm256_set1_epi8(char(horizontal_min_u8(lowest)));
    for (int v = 0; v < kVectors; ++v) {
        const __m256i out = _mm256_or_si256(
            _mm256_subs_epu8(lanes[v], m),
            _mm256_loadu_si256((const __m256i*)(pad_mask + 32 * v)));
        _mm256_storeu_si256((__m256i*)(s.out + 32 * v), out);
        uint16_t* sum = s.sum + 32 * v;
        const __m256i lo = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(out));
        const __m256i hi = _mm256_cvtepu8_epi16(_mm256_extracti128_si256(out, 1));
        if (s.first_path) {
            _mm256_storeu_si256((__m256i*)sum, lo);
            _mm256_storeu_si256((__m256i*)(sum + 16), hi);
            continue;
        }
        _mm256_storeu_si256((__m256i*)sum,
                            _mm256_add_epi16(_mm256_loadu_si256((const __m256i*)sum), lo));
        _mm256_storeu_si256((__m256i*)(sum + 16),
                            _mm256_add_epi16(_mm256_loadu_si256((const __m256i*)(sum + 16)), hi));
    }
}

using PathStepAvx2 = void (*)(const PathStep&, int, int, const uint8_t*);
PathStepAvx2 path_step_avx2_for(int padded_d) {
    switch (padded_d / 32) {
        case 1: return path_step_avx2<1>;
        case 2: return path_step_avx2<2>;
        case 3: return path_step_avx2<3>;
        case 4: return path_step_avx2<4>;
        case 5: return path_step_avx2<5>;
        case 6: return path_step_avx2<6>;
        case 7: return path_step_avx2<7>;
        default: return path_step_avx2<8>;
    }
}

// Winner-takes-all over the first `lanes` disparities of one pixel's S: the best
// index (first minimum), its cost and the lowest cost with |i - best| > 1.
struct Winner {
    int index;
    uint16_t cost, second;
};

Winner winner_portable(const uint16_t* sum, int lanes) {
    Winner w{0, sum[0], kNoSecond};
    for (int i = 1; i < lanes; ++i)
        if (sum[i] < w.cost) w = {i, sum[i], kNoSecond};
    for (int i = 0; i < lanes; ++i)
        if (std::abs(i - w.index) > 1) w.second = std::min(w.second, sum[i]);
    return w;
}

SGG_AVX2 inline uint16_t horizontal_min_u16(__m256i v) {
    const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    return uint16_t(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}

// `lanes` is a multiple of 16 here (num_disparities is).
SGG_AVX2 Winner winner_avx2(uint16_t* sum, int lanes) {
    __m256i lowest = _mm256_set1_epi16(-1);
    for (int i = 0; i < lanes; i += 16)
        lowest = _mm256_min_epu16(lowest, _mm256_loadu_si256((const __m256i*)(sum + i)));
    Winner w{0, horizontal_min_u16(lowest), kNoSecond};
    const __m256i target = _mm256_set1_epi16(int16_t(w.cost));
    for (int i = 0; i < lanes; i += 16) {
        const unsigned mask = unsigned(_mm256_movemask_epi8(
            _mm256_cmpeq_epi16(target, _mm256_loadu_si256((const __m256i*)(sum + i)))));
        if (mask) {
            w.index = i + __builtin_ctz(mask) / 2;
            break;
        }
    }
    // Mask best-1..best+1 in place, take the min, restore.
    const int lo = std::max(0, w.index - 1), hi = std::min(lanes - 1, w.index + 1);
    uint16_t saved[3];
    for (int i = lo; i <= hi; ++i) saved[i - lo] = sum[i], sum[i] = kNoSecond;
    lowest = _mm256_set1_epi16(-1);
    for (int i = 0; i < lanes; i += 16)
        lowest = _mm256_min_epu16(lowest, _mm256_loadu_si256((const __m256i*)(sum + i)));
    w.second = horizontal_min_u16(lowest);
    for (int i = lo; i <= hi; ++i) sum[i] = saved[i - lo];
    return w;
}

// Right-image WTA from the same S: right pixel xr = x - min_d - i takes the lowest
// S(xr + min_d + i, i); candidates arrive in increasing x and a strict < keeps the
// first. right_min/right_arg are indexed by reversed xr (j0 + i).
void right_update_portable(const uint16_t* sum, int lanes, uint16_t* right_min,
                           uint16_t* right_arg) {
    for (int i = 0; i < lanes; ++i)
        if (sum[i] < right_min[i]) right_min[i] = sum[i], right_arg[i] = uint16_t(i);
}

// `lanes` is a multiple of 16 here (num_disparities is).
SGG_AVX2 void right_update_avx2(const uint16_t* sum, int lanes, uint16_t* right_min,
                                uint16_t* right_arg) {
    __m256i index = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __m256i step = _mm256_set1_epi16(16);
    for (int i = 0; i < lanes; i += 16) {
        const __m256i s = _mm256_loadu_si256((const __m256i*)(sum + i));
        const __m256i r = _mm256_loadu_si256((const __m256i*)(right_min + i));
        const __m256i a = _mm256_loadu_si256((const __m256i*)(right_arg + i));
        const __m256i better = _mm256_cmpgt_epi16(r, s);
        _mm256_storeu_si256((__m256i*)(right_min + i), _mm256_min_epi16(r, s));
        _mm256_storeu_si256((__m256i*)(right_arg + i), _mm256_blendv_epi8(a, index, better));
        index = _mm256_add_epi16(index, step);
    }
}

// Birchfield–Tomasi
// Birchfield–Tomasi: min / max of a pixel and its two half-pixel interpolants.
void bt_extrema(const uint8_t* row, int width, uint8_t* lo, uint8_t* hi) {
    for (int x = 0; x < width; ++x) {
        const int c = row[x];
        const int l = (c + row[std::max(0, x - 1)] + 1) / 2;
        const int r = (c + row[std::min(width - 1, x + 1)] + 1) / 2;
        lo[x] = uint8_t(std::min({c, l, r}));
        hi[x] = uint8_t(std::max({c, l, r}));
    }
}

void require_not_null(const void* p, const char* what) {
    if (!p) throw Error(kNullPointer, std::string("sgm: ") + what + " is NULL");
}

void require_stride(const char* what, size_t stride, int32_t width) {
    if (stride < size_t(width))
        throw Error(kInvalidArgument, std::string("sgm: ") + what + " = " +
                                          std::to_string(stride) + " is less than width " +
                                          std::to_string(width));
}

// 3x3 median over the valid (non-zero) neighbours of each valid pixel; rows
// [y_begin, y_end) of dst from src (both width x height, dense).
void median3_rows(const float* src, int width, int height, int y_begin, int y_end, float* dst,
                  size_t dst_stride) {
    for (int y = y_begin; y < y_end; ++y) {
        for (int x = 0; x < width; ++x) {
            const float centre = src[size_t(y) * width + x];
            if (centre == 0.0f) continue;
            float values[9];
            int n = 0;
            for (int dy = -1; dy <= 1; ++dy) {
                const int yy = y + dy;
                if (yy < 0 || yy >= height) continue;
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx;
                    if (xx < 0 || xx >= width) continue;
                    const float v = src[size_t(yy) * width + xx];
                    if (v != 0.0f) values[n++] = v;
                }
            }
            // Upper median for an even count: always one of the inputs, so integer
            // disparities stay integers.
            std::nth_element(values, values + n / 2, values + n);
            dst[size_t(y) * dst_stride + x] = values[n / 2];
        }
    }
}

}  // namespace

void census_byte_planes(const uint8_t* image, size_t stride, int width, int height, int cw,
                        int ch, int y_begin, int y_end, bool reverse, size_t plane_row_length,
                        uint8_t* planes, size_t plane_size) {
    std::vector<uint8_t> row_buf;
    const int rx = cw / 2, ry = ch / 2;
    const int padded_w = width + 2 * rx;
    std::vector<const uint8_t*> rows(ch);
    row_buf.resize(size_t(padded_w) * ch + width);
    uint8_t* bits = row_buf.data() + size_t(padded_w) * ch;
    for (int y = y_begin; y < y_end; ++y) {
        // Replicate-padded copies of rows y - ry .. y + ry.
        for (int r = 0; r < ch; ++r) {
            const int sy = std::clamp(y - ry + r, 0, height - 1);
            const uint8_t* src = image + size_t(sy) * stride;
            uint8_t* dst = row_buf.data() + size_t(r) * padded_w;
            std::memset(dst, src[0], rx);
            std::memcpy(dst + rx, src, width);
            std::memset(dst + rx + width, src[width - 1], rx);
            rows[r] = dst;
        }
        const uint8_t* centre = rows[ry] + rx;
        int neighbour = 0;
        for (int wy = 0; wy < ch; ++wy) {
            for (int wx = 0; wx < cw; ++wx) {
                if (wy == ry && wx == rx) continue;
                const int plane = neighbour / 8, bit = neighbour % 8;
                if (bit == 0) std::memset(bits, 0, width);
                const uint8_t* nb = rows[wy] + wx;
                for (int x = 0; x < width; ++x) bits[x] |= uint8_t((nb[x] < centre[x]) << bit);
                ++neighbour;
                const bool plane_done = bit == 7 || neighbour == cw * ch - 1;
                if (!plane_done) continue;
                uint8_t* out = planes + plane * plane_size + size_t(y) * plane_row_length;
                if (reverse) {
                    for (int x = 0; x < width; ++x) out[width - 1 - x] = bits[x];
                } else {
                    std::memcpy(out, bits, width);
                }
            }
        }
    }
}

bool sgm_avx2_supported() { return __builtin_cpu_supports("avx2"); }

void validate_sgm_params(const SgmParams& p, int32_t width, int32_t height) {
    check_range("sgm.width", width, 1, 16384);
    check_range("sgm.height", height, 1, 16384);
    check_range("sgm.min_disparity", p.min_disparity, 0, 512);
    check_range("sgm.num_disparities", p.num_disparities, 16, 256);
    if (p.num_disparities % 16 != 0)
        throw Error(kInvalidArgument, "sgm.num_disparities = " + std::to_string(p.num_disparities) +
                                          " must be a multiple of 16 in [16, 256]");
    check_range("sgm.census_width", p.census_width, 5, 9);
    check_range("sgm.census_height", p.census_height, 5, 7);
    if (p.census_width % 2 == 0)
        throw Error(kInvalidArgument, "sgm.census_width = " + std::to_string(p.census_width) +
                                          " must be odd (5, 7 or 9)");
    if (p.census_height % 2 == 0)
        throw Error(kInvalidArgument, "sgm.census_height = " + std::to_string(p.census_height) +
                                          " must be odd (5 or 7)");
    check_range("sgm.bt_weight", p.bt_weight, 0.0f, 4.0f);
    if (p.paths != 4 && p.paths != 8 && p.paths != 16)
        throw Error(kInvalidArgument,
                    "sgm.paths = " + std::to_string(p.paths) + " must be 4, 8 or 16");
    check_range("sgm.p1", p.p1, 1, kSgmMaxP2);
    check_range("sgm.p2", p.p2, p.p1, kSgmMaxP2);  // P2 >= P1
    check_range("sgm.uniqueness_ratio", p.uniqueness_ratio, 0.0f, 0.5f);
    check_range("sgm.lr_max_diff", p.lr_max_diff, 0, 16);
    check_range("sgm.segment_min_size", p.segment_min_size, 0, 1000000);
    check_range("sgm.segment_max_diff", p.segment_max_diff, 0.0f, 16.0f);
    check_range("sgm.threads", p.threads, 1, 256);
}

size_t sgm_working_bytes(const SgmParams& p, int32_t width, int32_t height) {
    const size_t w = size_t(width);
    const size_t dp = size_t(round_up(p.num_disparities, 32));
    const int stripes = stripe_count(height);
    const size_t stripe_rows = size_t((height + stripes - 1) / stripes + 2 * kSgmWarmupRows);
    const size_t active = size_t(std::min(p.threads, stripes));
    const size_t census_bytes = size_t((p.census_width * p.census_height - 1 + 7) / 8);
    const size_t right_w = w + p.min_disparity + dp + 32;
    const size_t slots = p.paths == 16 ? 3 : 2;
    const size_t per_stripe = std::min(size_t(height), stripe_rows) * w * dp * 2 +  // S
                              size_t(p.paths) * slots * w * (dp + 2 * kGuard) +    // L' rows
                              w * dp +                                              // C row
                              right_w * 4 + w * 6;                                  // WTA rows
    const size_t shared = census_bytes * size_t(height) * (w + right_w) +  // census planes
                          size_t(height) * (w + right_w) * 3 +             // grey + BT extrema
                          w * size_t(height) * (sizeof(float) + 1);  // post
    return active * per_stripe + shared;
}

SgmMatcher::SgmMatcher(const SgmParams& p) : params_(p) {
    validate_sgm_params(p, 1, 1);
    isa_ = sgm_avx2_supported() ? SgmIsa::kAvx2 : SgmIsa::kPortable;
    p2_table_.resize(256);
    for (int g = 0; g < 256; ++g) {
        // Hirschmüller's P2 adaptation, bounded: a strong intensity edge along the path
        // makes a depth jump cheaper, P2·32/(32 + |ΔI|), never below P1.
        const int adapted = p.p2_adaptive ? p.p2 * 32 / (32 + g) : p.p2;
        p2_table_[g] = uint8_t(std::max(p.p1, adapted));
    }
}

void SgmMatcher::set_isa(SgmIsa isa) {
    if (isa == SgmIsa::kAvx2 && !sgm_avx2_supported())
        throw Error(kUnsupported, "sgm: the AVX2 kernels were requested but this CPU lacks AVX2");
    isa_ = isa;
}

void SgmMatcher::match(const uint8_t* left, size_t left_stride, const uint8_t* right,
                       size_t right_stride, int32_t width, int32_t height, float* disparity,
                       size_t disparity_stride, float* confidence, size_t confidence_stride) {
    validate_sgm_params(params_, width, height);
    require_not_null(left, "left image");
    require_not_null(right, "right image");
    require_not_null(disparity, "disparity output");
    require_stride("left_stride", left_stride, width);
    require_stride("right_stride", right_stride, width);
    require_stride("disparity_stride", disparity_stride, width);
    if (confidence) require_stride("confidence_stride", confidence_stride, width);

    const SgmParams& p = params_;
    width_ = width;
    height_ = height;
    padded_d_ = round_up(p.num_disparities, 32);
    census_bytes_ = (p.census_width * p.census_height - 1 + 7) / 8;
    const size_t w = size_t(width), h = size_t(height);
    const size_t right_w = w + size_t(p.min_disparity) + size_t(padded_d_) + 32;

    // Census planes (right rows reversed and zero padded past the left image edge;
    // those lanes are overwritten with the maximum cost later).
    left_planes_.assign(size_t(census_bytes_) * h * w, 0);
    right_planes_.assign(size_t(census_bytes_) * h * right_w, 0);
    const bool use_bt = p.bt_weight > 0.0f;
    const size_t bt_size = use_bt ? h : 0;
    left_grey_.assign(bt_size * w, 0);
    left_bt_min_.assign(bt_size * w, 0);
    left_bt_max_.assign(bt_size * w, 0);
    right_grey_rev_.assign(bt_size * right_w, 0);
    right_bt_min_rev_.assign(bt_size * right_w, 0);
    right_bt_max_rev_.assign(bt_size * right_w, 0);
    constexpr int kRowsPerTask = 16;
    const int row_tasks = (height + kRowsPerTask - 1) / kRowsPerTask;
    parallel_for(row_tasks, p.threads, [&](int task) {
        const int y0 = task * kRowsPerTask, y1 = std::min(height, y0 + kRowsPerTask);
        census_byte_planes(left, left_stride, width, height, p.census_width, p.census_height,
                           y0, y1, false, w, left_planes_.data(), h * w);
        census_byte_planes(right, right_stride, width, height, p.census_width, p.census_height,
                           y0, y1, true, right_w, right_planes_.data(), h * right_w);
        if (!use_bt) return;
        std::vector<uint8_t> lo(w), hi(w);
        for (int y = y0; y < y1; ++y) {
            const uint8_t* l = left + size_t(y) * left_stride;
            const uint8_t* r = right + size_t(y) * right_stride;
            std::memcpy(&left_grey_[size_t(y) * w], l, w);
            bt_extrema(l, width, &left_bt_min_[size_t(y) * w], &left_bt_max_[size_t(y) * w]);
            bt_extrema(r, width, lo.data(), hi.data());
            for (size_t x = 0; x < w; ++x) {
                const size_t j = size_t(y) * right_w + (w - 1 - x);
                right_grey_rev_[j] = r[x];
                right_bt_min_rev_[j] = lo[x];
                right_bt_max_rev_[j] = hi[x];
            }
        }
    });

    // The grey left image is also needed for the adaptive P2 (|ΔI| along each path).
    if (!use_bt) {
        left_grey_.resize(h * w);
        for (size_t y = 0; y < h; ++y) std::memcpy(&left_grey_[y * w], left + y * left_stride, w);
    }

    const int stripes = stripe_count(height);
    const int active = std::min(p.threads, stripes);
    if (int(stripe_buffers_.size()) < active) stripe_buffers_.resize(active);
    std::vector<int> free_buffers;
    for (int i = 0; i < active; ++i) free_buffers.push_back(i);
    std::mutex buffers_mutex;
    parallel_for(stripes, p.threads, [&](int stripe) {
        int slot;
        {
            std::lock_guard<std::mutex> lock(buffers_mutex);
            slot = free_buffers.back();
            free_buffers.pop_back();
        }
        try {
            run_stripe(stripe, stripes, stripe_buffers_[slot], disparity, disparity_stride,
                       confidence, confidence_stride);
        } catch (...) {
            std::lock_guard<std::mutex> lock(buffers_mutex);
            free_buffers.push_back(slot);
            throw;
        }
        std::lock_guard<std::mutex> lock(buffers_mutex);
        free_buffers.push_back(slot);
    });

    // Post-processing on the whole image (needs neighbours across stripe seams).
    if (p.median3) {
        scratch_.resize(w * h);
        for (size_t y = 0; y < h; ++y)
            std::memcpy(&scratch_[y * w], disparity + y * disparity_stride, w * sizeof(float));
        parallel_for(row_tasks, p.threads, [&](int task) {
            const int y0 = task * kRowsPerTask, y1 = std::min(height, y0 + kRowsPerTask);
            median3_rows(scratch_.data(), width, height, y0, y1, disparity, disparity_stride);
        });
    }
    if (p.segment_min_size > 0) {
        // Flood fill of 4-connected segments whose neighbour steps are <= segment_max_diff.
        segment_visited_.assign(w * h, 0);
        std::vector<int32_t> stack, members;
        auto value = [&](size_t idx) { return disparity[(idx / w) * disparity_stride + idx % w]; };
        for (size_t seed = 0; seed < w * h; ++seed) {
            if (segment_visited_[seed] || value(seed) == 0.0f) continue;
            members.clear();
            stack.assign(1, int32_t(seed));
            segment_visited_[seed] = 1;
            while (!stack.empty()) {
                const size_t idx = size_t(stack.back());
                stack.pop_back();
                members.push_back(int32_t(idx));
                const size_t x = idx % w, y = idx / w;
                const float v = value(idx);
                const size_t neighbours[4] = {x > 0 ? idx - 1 : idx, x + 1 < w ? idx + 1 : idx,
                                              y > 0 ? idx - w : idx, y + 1 < h ? idx + w : idx};
                for (size_t n : neighbours) {
                    if (segment_visited_[n]) continue;
                    const float nv = value(n);
                    if (nv == 0.0f || std::fabs(nv - v) > p.segment_max_diff) continue;
                    segment_visited_[n] = 1;
                    stack.push_back(int32_t(n));
                }
            }
            if (int32_t(members.size()) >= p.segment_min_size) continue;
            for (int32_t idx : members) {
                const size_t x = size_t(idx) % w, y = size_t(idx) / w;
                disparity[y * disparity_stride + x] = 0.0f;
                if (confidence) confidence[y * confidence_stride + x] = 0.0f;
            }
        }
    }
}

void SgmMatcher::run_stripe(int stripe, int num_stripes, StripeBuffers& buf, float* disparity,
                            size_t disparity_stride, float* confidence,
                            size_t confidence_stride) {
    const SgmParams& p = params_;
    const int W = width_, H = height_, Dp = padded_d_, D = p.num_disparities;
    const int min_d = p.min_disparity;
    const size_t w = size_t(W);
    const size_t right_w = w + size_t(min_d) + size_t(Dp) + 32;
    const int out_begin = int(int64_t(stripe) * H / num_stripes);
    const int out_end = int(int64_t(stripe + 1) * H / num_stripes);
    const int row_begin = std::max(0, out_begin - kSgmWarmupRows);
    const int row_end = std::min(H, out_end + kSgmWarmupRows);
    const size_t rows = size_t(row_end - row_begin);
    const size_t pixel_stride = size_t(Dp + 2 * kGuard);
    const size_t row_bytes = w * pixel_stride;
    const bool avx2 = isa_ == SgmIsa::kAvx2;

    const std::vector<Direction> dirs = path_directions(p.paths);
    const int slots = p.paths == 16 ? 3 : 2;
    // S of every aggregated row of this stripe (each pixel's first path overwrites it).
    buf.sum.resize(rows * w * size_t(Dp));
    buf.path_rows.assign(dirs.size() * slots * row_bytes + pixel_stride, 0xFF);
    buf.cost_row.resize(w * size_t(Dp));
    buf.right_min.resize(right_w);
    buf.right_arg.resize(right_w);
    buf.best.resize(w);
    buf.best_cost.resize(w);
    buf.second_cost.resize(w);

    // A predecessor outside the image or the stripe: all L' = 0, so L = C.
    uint8_t* zero_pred = buf.path_rows.data() + dirs.size() * slots * row_bytes + kGuard;
    std::memset(zero_pred, 0, size_t(Dp));
    std::vector<uint8_t> pad_mask(size_t(Dp), 0);
    for (int i = D; i < Dp; ++i) pad_mask[i] = 0xFF;

    auto lanes_of = [&](size_t dir, int y, int x) {
        return buf.path_rows.data() + (dir * slots + size_t(y % slots)) * row_bytes +
               size_t(x) * pixel_stride + kGuard;
    };
    std::vector<const uint8_t*> left_planes(census_bytes_), right_planes(census_bytes_);
    auto compute_cost_row = [&](int y) {
        for (int k = 0; k < census_bytes_; ++k) {
            left_planes[k] = &left_planes_[(size_t(k) * H + y) * w];
            right_planes[k] = &right_planes_[(size_t(k) * H + y) * right_w];
        }
        const bool bt = p.bt_weight > 0.0f;
        const size_t li = bt ? size_t(y) * w : 0, ri = bt ? size_t(y) * right_w : 0;
        CostRowArgs a{left_planes.data(), right_planes.data(), census_bytes_,
                      bt ? &left_grey_[li] : nullptr, bt ? &left_bt_min_[li] : nullptr,
                      bt ? &left_bt_max_[li] : nullptr, bt ? &right_grey_rev_[ri] : nullptr,
                      bt ? &right_bt_min_rev_[ri] : nullptr,
                      bt ? &right_bt_max_rev_[ri] : nullptr,
                      bt ? int(std::lround(p.bt_weight * 16.0f)) : 0, W, min_d, Dp,
                      buf.cost_row.data()};
        if (avx2) cost_row_avx2(a); else cost_row_portable(a);
        // Disparities whose right pixel is outside the image get the maximum cost,
        // padding lanes 255 (their L then saturates and never wins).
        for (int x = 0; x < W; ++x) {
            uint8_t* c = &buf.cost_row[size_t(x) * Dp];
            for (int i = std::max(0, x - min_d + 1); i < D; ++i) c[i] = kSgmMaxCost;
            for (int i = D; i < Dp; ++i) c[i] = 0xFF;
        }
    };
    const PathStepAvx2 step_avx2 = path_step_avx2_for(Dp);
    const uint8_t* grey = left_grey_.data();
    auto step = [&](size_t dir, int x, int y, uint16_t* sum_row) {
        const Direction d = dirs[dir];
        const int px = x - d.dx, py = y - d.dy;
        const bool inside = px >= 0 && px < W && py >= row_begin && py < row_end;
        const uint8_t* pred = inside ? lanes_of(dir, py, px) : zero_pred;
        const int p2 = inside ? p2_table_[std::abs(int(grey[size_t(y) * w + x]) -
                                                   int(grey[size_t(py) * w + px]))]
                              : p.p2;
        // Direction 0 (left to right) is the first path of every pixel.
        const PathStep s{&buf.cost_row[size_t(x) * Dp], pred, lanes_of(dir, y, x),
                         sum_row + size_t(x) * Dp, dir == 0};
        if (avx2) step_avx2(s, p.p1, p2, pad_mask.data());
        else path_step_portable(s, p.p1, p2, Dp, pad_mask.data());
    };

    // Top-down sweep: paths from above and both horizontal ones.
    for (int y = row_begin; y < row_end; ++y) {
        compute_cost_row(y);
        uint16_t* sum_row = &buf.sum[size_t(y - row_begin) * w * Dp];
        for (int x = 0; x < W; ++x)
            for (size_t dir = 0; dir < dirs.size(); ++dir)
                if (dirs[dir].dy > 0 || (dirs[dir].dx == 1 && dirs[dir].dy == 0))
                    step(dir, x, y, sum_row);
        for (int x = W - 1; x >= 0; --x)
            for (size_t dir = 0; dir < dirs.size(); ++dir)
                if (dirs[dir].dx == -1 && dirs[dir].dy == 0) step(dir, x, y, sum_row);
    }

    // Bottom-up sweep: paths from below; then each output row is complete.
    const bool full_strip = p.match_left_strip;
    for (int y = row_end - 1; y >= row_begin; --y) {
        compute_cost_row(y);
        uint16_t* sum_row = &buf.sum[size_t(y - row_begin) * w * Dp];
        for (int x = 0; x < W; ++x)
            for (size_t dir = 0; dir < dirs.size(); ++dir)
                if (dirs[dir].dy < 0) step(dir, x, y, sum_row);
        if (y < out_begin || y >= out_end) continue;

        std::fill(buf.right_min.begin(), buf.right_min.end(), kNoRightMatch);
        std::fill(buf.right_arg.begin(), buf.right_arg.end(), 0);
        for (int x = 0; x < W; ++x) {
            uint16_t* s = sum_row + size_t(x) * Dp;
            const int lanes = std::min(D, x - min_d + 1);  // right pixel inside the image
            buf.best[x] = -1;
            if (lanes <= 0) continue;
            uint16_t* rmin = &buf.right_min[size_t(W - 1 - x + min_d)];
            uint16_t* rarg = &buf.right_arg[size_t(W - 1 - x + min_d)];
            const bool full = lanes == D;
            if (avx2 && full) right_update_avx2(s, lanes, rmin, rarg);
            else right_update_portable(s, lanes, rmin, rarg);
            if (!full && !full_strip) continue;
            const Winner win = avx2 && full ? winner_avx2(s, lanes) : winner_portable(s, lanes);
            buf.best[x] = int16_t(win.index);
            buf.best_cost[x] = win.cost;
            buf.second_cost[x] = win.second;
        }

        float* out = disparity + size_t(y) * disparity_stride;
        float* conf = confidence ? confidence + size_t(y) * confidence_stride : nullptr;
        for (int x = 0; x < W; ++x) {
            out[x] = 0.0f;
            if (conf) conf[x] = 0.0f;
            const int i = buf.best[x];
            if (i < 0) continue;
            const uint16_t* s = sum_row + size_t(x) * Dp;
            const float best = buf.best_cost[x], second = buf.second_cost[x];
            if (p.uniqueness_ratio > 0.0f && buf.second_cost[x] != kNoSecond &&
                best > (1.0f - p.uniqueness_ratio) * second)
                continue;
            if (p.lr_check) {
                const int right_i = buf.right_arg[size_t(W - 1 - (x - min_d - i))];
                if (std::abs(right_i - i) > p.lr_max_diff) continue;
            }
            const int lanes = std::min(D, x - min_d + 1);
            float d = float(min_d + i);
            if (p.subpixel && i > 0 && i < lanes - 1) {
                // Equiangular (V) fit: census costs grow linearly away from the match,
                // and a parabola through them locks onto integers (measured on the
                // fractional-shift test: mean error 0.18-0.22 px vs 0.12-0.18 px).
                const int below = s[i - 1], centre = s[i], above = s[i + 1];
                const int slope = std::max(below, above) - centre;
                if (slope > 0) d += 0.5f * float(below - above) / float(slope);
            }
            // 0 means invalid, so a match at infinity is reported as 1/16 px (rc_visard).
            out[x] = std::max(d, 0.0625f);
            if (conf) conf[x] = second > 0.0f && buf.second_cost[x] != kNoSecond
                                    ? std::clamp(1.0f - best / second, 0.0f, 1.0f)
                                    : 1.0f;
        }
    }
}

}  // namespace sgg::detail
