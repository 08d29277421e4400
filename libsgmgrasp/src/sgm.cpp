// Semi-Global Matching; see sgm.hpp for the pipeline, cost scale, memory and the
// run-time choice between the portable and the AVX2 kernels.
#include "sgm.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>
#include <type_traits>
#include <utility>

#include "error.hpp"
#include "parallel.hpp"

namespace sgg::detail {
namespace {

#define SGG_AVX2 __attribute__((target("avx2")))

// Path rows: each pixel's Dp lanes fill the start of a 64-byte aligned slot of Dp + 64
// bytes whose last 64 bytes are 0xFF (and a 0xFF lead of kPathRowLead bytes precedes
// the first slot), so that the d-1 / d+1 neighbours of the first / last lane read 255
// (and P1 + 255 saturates, never winning the min) while the loads and stores of the
// lanes themselves never split a cache line. Two guard pixels with zero lanes (a
// predecessor outside the image: L' = 0) sit at each end of a row.
constexpr size_t kPathRowLead = 64;
constexpr int kGuardPixels = 2;
constexpr uint16_t kNoRightMatch = 0x7FFF;  // above any sum (16 x 255), signed-safe
constexpr uint16_t kNoSecond = 0xFFFF;

struct Direction {
    int dx, dy;  // the predecessor of (x, y) along the path is (x - dx, y - dy)
};

// The non-horizontal paths of the top-down sweep (predecessor above); the bottom-up
// sweep uses the same with dy negated, and each sweep adds one horizontal path
// (left to right top-down, right to left bottom-up). 16 paths add the "knight"
// directions that Hirschmüller steps as one axis plus one diagonal step.
std::vector<Direction> downward_directions(int paths) {
    std::vector<Direction> dirs = {{0, 1}};
    if (paths >= 5) dirs.insert(dirs.end(), {{1, 1}, {-1, 1}});
    if (paths >= 16) dirs.insert(dirs.end(), {{2, 1}, {-2, 1}, {1, 2}, {-1, 2}});
    return dirs;
}

// 3 and 5 paths (OpenCV SGBM_3WAY's and SGBM's sets) run as one top-down sweep with
// an 8-bit S; 4, 8 and 16 as two sweeps over a stored 16-bit S.
bool single_sweep(int paths) { return paths == 3 || paths == 5; }

int round_up(int v, int m) { return (v + m - 1) / m * m; }

// First row of band `band` of `bands` equal bands of `height` rows (the stripes, and
// the bands of the segment labelling).
int band_begin(int band, int bands, int height) { return int(int64_t(band) * height / bands); }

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
    int x_begin, width, min_disparity, padded_d;  // columns [x_begin, width)
    uint8_t* cost;  // width x padded_d
};

inline int bt_dissimilarity(int il, int lmin, int lmax, int ir, int rmin, int rmax) {
    const int d_left = std::max({0, il - rmax, rmin - il});
    const int d_right = std::max({0, ir - lmax, lmin - ir});
    return std::min(d_left, d_right);
}

void cost_row_portable(const CostRowArgs& a) {
    for (int x = a.x_begin; x < a.width; ++x) {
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
    // Locals, so the stores to the cost row cannot make the compiler reload them.
    const int census_bytes = a.census_bytes;
    const uint8_t* left_planes[8];
    const uint8_t* right_planes[8];
    for (int k = 0; k < census_bytes; ++k)
        left_planes[k] = a.left_planes[k], right_planes[k] = a.right_planes[k];
    const bool bt = a.bt_weight_q > 0;
    const int padded_d = a.padded_d;
    for (int x = a.x_begin; x < a.width; ++x) {
        const int j0 = a.width - 1 - x + a.min_disparity;
        uint8_t* out = a.cost + size_t(x) * size_t(padded_d);
        __m256i left_bytes[8];
        for (int k = 0; k < census_bytes; ++k)
            left_bytes[k] = _mm256_set1_epi8(char(left_planes[k][x]));
        for (int i = 0; i < padded_d; i += 32) {
            __m256i c = zero;
            for (int k = 0; k < census_bytes; ++k) {
                const __m256i r = _mm256_loadu_si256((const __m256i*)(right_planes[k] + j0 + i));
                c = _mm256_add_epi8(c, popcount_bytes(_mm256_xor_si256(left_bytes[k], r)));
            }
            if (bt) {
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

// ---------------------------------------------------------------------------
// Path aggregation: one call per image row and sweep, whole-row loops inside
// (sgm_kernels.hpp), instantiated for three vector-traits types.

// What a row adds to S: nothing (warm-up rows), S = sum (kStore; kStream with
// non-temporal stores to 64-byte aligned memory, for the S volume that the bottom-up
// sweep reads back long after it has left the cache, so fetching its lines before
// writing them would be wasted), or S = sum_in + sum (kAdd).
enum class SumMode { kNone, kStore, kStream, kAdd };

// Winner-takes-all and right-image WTA of a row of S (8-bit: the single sweeps; 16-bit:
// the two sweeps), run by the aggregation on each pixel whose S it completes (see
// wta_pixel).
template <typename S>
struct WtaRow {
    int width, num_disparities, min_disparity;
    bool full_strip;           // also the pixels whose range is cut by the left image edge
    const S* exclude;          // Dp zero lanes, then Dp all-ones lanes
    const S* window;           // Dp zero lanes, three all-ones, Dp zero lanes
    S* right_min;              // by reversed right x: right pixel xr = x - min_d - i at
    S* right_arg;              // W - 1 - x + min_d + i; 0xFF- (8-bit) / kNoRightMatch-filled
    int16_t* best;             // per x: index (-1: none), its S, the second lowest S with
    uint16_t* best_cost;       // |i - index| > 1 (kNoSecond: no such lane), and the S of
    uint16_t* second_cost;     // index - 1 and index + 1 (0 outside the pixel's lanes)
    uint16_t* below_cost;
    uint16_t* above_cost;
    // 8-bit only. nullptr: second_cost is the exact second best. Else the uniqueness
    // test is done here (and second_cost stays kNoSecond): a pixel whose best S is b
    // keeps its winner only if no lane outside the window is below unique_bound[b]
    // (> 255: none may exist), the smallest second best that passes the test of finish_row.
    const uint16_t* unique_bound;
};
using WtaU8 = WtaRow<uint8_t>;
using WtaU16 = WtaRow<uint16_t>;

// One row of one sweep. The horizontal path (predecessor x - 1, or x + 1 when
// `reverse`) is kept in registers; the num_dirs others read the L' of their
// predecessor row and write this row's. Path rows hold one slot of pixel_stride bytes
// per pixel (lanes first, then 0xFF guard bytes) and two zero-lane
// guard pixels at each end, so x - dx is always addressable.
struct AggregateRow {
    const uint8_t* cost;          // width x Dp matching costs of the row
    int x_begin, width;           // the columns [x_begin, width) are aggregated
    size_t pixel_stride;
    int num_dirs;                 // non-horizontal paths of this sweep (0, 1, 3 or 7)
    const uint8_t* pred[7];       // lane 0 of pixel 0 of each predecessor row
    int pred_dx[7];               // predecessor pixel is x - pred_dx
    uint8_t* out[7];              // lane 0 of pixel 0 of this row's L' per path
    const uint8_t* p2[8];         // P2 per pixel: [k] for path k, [num_dirs] horizontal
    int p1;
    bool reverse;
    SumMode sum_mode;
    void* sum;                    // width x Dp of the kernel's Sum type (uint16_t or uint8_t)
    const void* sum_in;
    const uint8_t* pad_mask;      // Dp bytes, 0xFF on lanes >= num_disparities
    // Optional: also run a right-to-left path over another row (cost, P2 per pixel),
    // adding its L' to that row's S in place. nullptr: none.
    const uint8_t* trail_cost;
    const uint8_t* trail_p2;
    void* trail_sum;
    // Optional: the WTA of each pixel whose S this call completes (the trailing row's,
    // or with kAdd and no trailing path this row's), of the kernel's Sum type (wta for
    // uint8_t, wta16 for uint16_t). nullptr: none.
    const WtaU8* wta;
    const WtaU16* wta16;
};
using AggregateRowFn = void (*)(const AggregateRow&);


// The per-pixel outcome of a row's WTA and what finish_row turns it into. The arrays
// are padded to a multiple of 16 pixels (best = -1 there).
struct FinishRow {
    const int16_t* best;           // WTA index, -1: none
    const uint16_t* best_cost;     // its S, the second best (kNoSecond: none), and the
    const uint16_t* second_cost;   // S at best - 1 / best + 1 (see WtaRow)
    const uint16_t* below_cost;
    const uint16_t* above_cost;
    const int16_t* right_best;     // the right image's WTA index at the pixel's match
    int width, min_disparity, num_disparities;
    float uniqueness_ratio;        // 0: no test
    bool lr_check;
    int lr_max_diff;
    bool subpixel;
    float* disparity;              // the output row, 0 = invalid
    float* confidence;             // optional (nullptr): 1 - best / second, 0 where invalid
};

// 0, 1, ..., 255: the lane index vectors of the right-image WTA (8- and 16-bit).
template <typename T>
struct LaneIndex {
    alignas(64) T v[256];
    constexpr LaneIndex() : v() {
        for (int i = 0; i < 256; ++i) v[i] = T(i);
    }
};
template <typename T>
constexpr LaneIndex<T> kLaneIndices{};

namespace portable {
// Plain C++ on 16-lane arrays (the compiler vectorises them for the baseline ISA).
struct V {
    static constexpr int kLanes = 16;
    struct T { uint8_t b[16]; };
    struct U { uint16_t h[8]; };
    static T load(const uint8_t* p) { T t; std::memcpy(t.b, p, 16); return t; }
    static void store(uint8_t* p, T t) { std::memcpy(p, t.b, 16); }
    static T set1(uint8_t v) { T t; for (auto& b : t.b) b = v; return t; }
    static T adds(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = uint8_t(std::min(255, a.b[i] + b.b[i]));
        return a;
    }
    static T subs(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = uint8_t(std::max(0, a.b[i] - b.b[i]));
        return a;
    }
    static T min(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = std::min(a.b[i], b.b[i]);
        return a;
    }
    static T or_(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] |= b.b[i];
        return a;
    }
    static T and_(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] &= b.b[i];
        return a;
    }
    static T reverse(T a) {
        std::reverse(a.b, a.b + 16);
        return a;
    }
    static T shift_in_low(T prev, T a) {
        T t;
        t.b[0] = prev.b[15];
        for (int i = 1; i < 16; ++i) t.b[i] = a.b[i - 1];
        return t;
    }
    static T shift_in_high(T a, T next) {
        T t;
        for (int i = 0; i < 15; ++i) t.b[i] = a.b[i + 1];
        t.b[15] = next.b[0];
        return t;
    }
    static uint8_t hmin(T a) { return *std::min_element(a.b, a.b + 16); }
    static T hmin_splat(T a) { return set1(hmin(a)); }
    static void hmin4(T a, T b, T c, T d, T* out) {
        out[0] = hmin_splat(a), out[1] = hmin_splat(b), out[2] = hmin_splat(c), out[3] = hmin_splat(d);
    }
    static void widen(T a, U& lo, U& hi) {
        for (int i = 0; i < 8; ++i) lo.h[i] = a.b[i], hi.h[i] = a.b[i + 8];
    }
    static U add16(U a, U b) {
        for (int i = 0; i < 8; ++i) a.h[i] = uint16_t(a.h[i] + b.h[i]);
        return a;
    }
    static U load16(const uint16_t* p) { U u; std::memcpy(u.h, p, 16); return u; }
    static void store16(uint16_t* p, U u) { std::memcpy(p, u.h, 16); }
    static U set1_16(uint16_t v) { U u; for (auto& h : u.h) h = v; return u; }
    static U min16(U a, U b) {
        for (int i = 0; i < 8; ++i) a.h[i] = std::min(a.h[i], b.h[i]);
        return a;
    }
    static U or16(U a, U b) {
        for (int i = 0; i < 8; ++i) a.h[i] |= b.h[i];
        return a;
    }
    static uint16_t hmin16(U a) { return *std::min_element(a.h, a.h + 8); }
    static int first_eq16(U a, uint16_t value) {
        for (int i = 0; i < 8; ++i)
            if (a.h[i] == value) return i;
        return -1;
    }
    static void keep_lower_or_equal16(U s, U index, uint16_t* min, uint16_t* arg) {
        for (int i = 0; i < 8; ++i)
            if (s.h[i] <= min[i]) min[i] = s.h[i], arg[i] = index.h[i];
    }
    static void stream16(uint16_t* p, U u) { store16(p, u); }
    static void fence() {}
    static int first_eq(T a, uint8_t value) {
        for (int i = 0; i < 16; ++i)
            if (a.b[i] == value) return i;
        return -1;
    }
    static T lt(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = a.b[i] < b.b[i] ? 0xFF : 0;
        return a;
    }
    static void keep_lower_or_equal(T s, T index, uint8_t* min, uint8_t* arg) {
        for (int i = 0; i < 16; ++i)
            if (s.b[i] <= min[i]) min[i] = s.b[i], arg[i] = index.b[i];
    }
    static T set_where_less(T acc, T a, T b, T bits) { return or_(acc, and_(lt(a, b), bits)); }
    static bool any_lt(T a, T b) {
        for (int i = 0; i < 16; ++i)
            if (a.b[i] < b.b[i]) return true;
        return false;
    }
};
#include "sgm_kernels.hpp"
}  // namespace portable

// The minimum of the 32 bytes of v in the low 16-bit lane (so also in byte 0).
SGG_AVX2 inline __m128i horizontal_min_u8_lane0(__m256i v) {
    __m128i m = _mm_min_epu8(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    m = _mm_min_epu8(m, _mm_srli_epi16(m, 8));
    return _mm_minpos_epu16(_mm_and_si128(m, _mm_set1_epi16(0xFF)));
}
SGG_AVX2 inline int horizontal_min_u8(__m256i v) {
    return _mm_cvtsi128_si32(horizontal_min_u8_lane0(v)) & 0xFFFF;
}
SGG_AVX2 inline uint16_t horizontal_min_u16(__m256i v) {
    const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    return uint16_t(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}

#pragma GCC push_options
#pragma GCC target("avx2")
namespace avx2 {
struct V {
    static constexpr int kLanes = 32;
    using T = __m256i;
    using U = __m256i;
    static T load(const uint8_t* p) { return _mm256_loadu_si256((const __m256i*)p); }
    static void store(uint8_t* p, T t) { _mm256_storeu_si256((__m256i*)p, t); }
    static T set1(uint8_t v) { return _mm256_set1_epi8(char(v)); }
    static T adds(T a, T b) { return _mm256_adds_epu8(a, b); }
    static T subs(T a, T b) { return _mm256_subs_epu8(a, b); }
    static T min(T a, T b) { return _mm256_min_epu8(a, b); }
    static T or_(T a, T b) { return _mm256_or_si256(a, b); }
    static T and_(T a, T b) { return _mm256_and_si256(a, b); }
    static T reverse(T a) {  // bytes within each 128-bit lane, then the two lanes
        const __m256i r = _mm256_shuffle_epi8(
            a, _mm256_setr_epi8(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 15, 14, 13,
                                12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0));
        return _mm256_permute4x64_epi64(r, 0x4E);
    }
    static T shift_in_low(T prev, T a) {
        return _mm256_alignr_epi8(a, _mm256_permute2x128_si256(prev, a, 0x21), 15);
    }
    static T shift_in_high(T a, T next) {
        return _mm256_alignr_epi8(_mm256_permute2x128_si256(a, next, 0x21), a, 1);
    }
    static uint8_t hmin(T a) { return uint8_t(horizontal_min_u8(a)); }
    static T hmin_splat(T a) { return _mm256_broadcastb_epi8(horizontal_min_u8_lane0(a)); }
    static void hmin4(T a, T b, T c, T d, T* out) {
        out[0] = hmin_splat(a), out[1] = hmin_splat(b), out[2] = hmin_splat(c), out[3] = hmin_splat(d);
    }
    static void widen(T a, U& lo, U& hi) {
        lo = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(a));
        hi = _mm256_cvtepu8_epi16(_mm256_extracti128_si256(a, 1));
    }
    static U add16(U a, U b) { return _mm256_add_epi16(a, b); }
    static U load16(const uint16_t* p) { return _mm256_loadu_si256((const __m256i*)p); }
    static void store16(uint16_t* p, U u) { _mm256_storeu_si256((__m256i*)p, u); }
    static U set1_16(uint16_t v) { return _mm256_set1_epi16(int16_t(v)); }
    static U min16(U a, U b) { return _mm256_min_epu16(a, b); }
    static U or16(U a, U b) { return _mm256_or_si256(a, b); }
    static uint16_t hmin16(U a) { return horizontal_min_u16(a); }
    static int first_eq16(U a, uint16_t value) {
        const unsigned m = unsigned(_mm256_movemask_epi8(_mm256_cmpeq_epi16(a, set1_16(value))));
        return m ? __builtin_ctz(m) / 2 : -1;
    }
    static void keep_lower_or_equal16(U s, U index, uint16_t* min, uint16_t* arg) {
        const U m = load16(min);
        const U lower = _mm256_min_epu16(s, m);
        store16(min, lower);
        store16(arg, _mm256_blendv_epi8(load16(arg), index, _mm256_cmpeq_epi16(lower, s)));
    }
    static void stream16(uint16_t* p, U u) { _mm256_stream_si256((__m256i*)p, u); }
    static void fence() { _mm_sfence(); }
    static int first_eq(T a, uint8_t value) {
        const unsigned m = unsigned(_mm256_movemask_epi8(_mm256_cmpeq_epi8(a, set1(value))));
        return m ? __builtin_ctz(m) : -1;
    }
    static T lt(T a, T b) {  // unsigned: flip the sign bits for the signed compare
        const __m256i bias = _mm256_set1_epi8(char(0x80));
        return _mm256_cmpgt_epi8(_mm256_xor_si256(b, bias), _mm256_xor_si256(a, bias));
    }
    static T select(T mask, T a, T b) { return _mm256_blendv_epi8(b, a, mask); }
    static void keep_lower_or_equal(T s, T index, uint8_t* min, uint8_t* arg) {
        const T m = load(min);
        store(min, _mm256_min_epu8(s, m));
        store(arg, select(lt(m, s), load(arg), index));
    }
    static T set_where_less(T acc, T a, T b, T bits) { return or_(acc, and_(lt(a, b), bits)); }
    static bool any_lt(T a, T b) { return _mm256_movemask_epi8(lt(a, b)) != 0; }
};
#include "sgm_kernels.hpp"
}  // namespace avx2
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw,avx512bitalg,avx512vbmi")
// GCC 12's AVX-512 cast/extract intrinsics start from _mm*_undefined_*() and trip a
// false -Wmaybe-uninitialized (and -Wuninitialized once inlined into the WTA).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
namespace avx512 {
struct V {
    static constexpr int kLanes = 64;
    using T = __m512i;
    using U = __m512i;
    static T load(const uint8_t* p) { return _mm512_loadu_si512(p); }
    static void store(uint8_t* p, T t) { _mm512_storeu_si512(p, t); }
    static T set1(uint8_t v) { return _mm512_set1_epi8(char(v)); }
    static T adds(T a, T b) { return _mm512_adds_epu8(a, b); }
    static T subs(T a, T b) { return _mm512_subs_epu8(a, b); }
    static T min(T a, T b) { return _mm512_min_epu8(a, b); }
    static T or_(T a, T b) { return _mm512_or_si512(a, b); }
    static T reverse(T a) {  // bytes within each 128-bit lane, then the four lanes
        const __m512i within = _mm512_set4_epi32(0x00010203, 0x04050607, 0x08090A0B, 0x0C0D0E0F);
        return _mm512_shuffle_i64x2(_mm512_shuffle_epi8(a, within), _mm512_shuffle_epi8(a, within),
                                    0x1B);
    }
    // Byte shifts across the whole vector: one two-source byte permute (VBMI) each.
    static T shift_in_low(T prev, T a) {  // index 127: byte 63 of prev, j - 1: byte j - 1 of a
        const __m512i index = _mm512_set_epi8(
            62, 61, 60, 59, 58, 57, 56, 55, 54, 53, 52, 51, 50, 49, 48, 47, 46, 45, 44, 43, 42,
            41, 40, 39, 38, 37, 36, 35, 34, 33, 32, 31, 30, 29, 28, 27, 26, 25, 24, 23, 22, 21,
            20, 19, 18, 17, 16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 127);
        return _mm512_permutex2var_epi8(a, index, prev);
    }
    static T shift_in_high(T a, T next) {  // j + 1: byte j + 1 of a, index 64: byte 0 of next
        const __m512i index = _mm512_set_epi8(
            64, 63, 62, 61, 60, 59, 58, 57, 56, 55, 54, 53, 52, 51, 50, 49, 48, 47, 46, 45, 44,
            43, 42, 41, 40, 39, 38, 37, 36, 35, 34, 33, 32, 31, 30, 29, 28, 27, 26, 25, 24, 23,
            22, 21, 20, 19, 18, 17, 16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1);
        return _mm512_permutex2var_epi8(a, index, next);
    }
    static uint8_t hmin(T a) {
        return uint8_t(horizontal_min_u8(
            _mm256_min_epu8(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1))));
    }
    static T hmin_splat(T a) {
        return _mm512_broadcastb_epi8(horizontal_min_u8_lane0(
            _mm256_min_epu8(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1))));
    }
    // Four reductions in one: pair the 256-bit halves of a|b and c|d, then the 128-bit
    // lanes, so that lane j of m holds the 16 partial minima of input j; then within the
    // lanes (byte 0 ends up the minimum; the zeros shifted in never reach it).
    static void hmin4(T a, T b, T c, T d, T* out) {
        const __m512i ab = _mm512_min_epu8(_mm512_shuffle_i64x2(a, b, 0x44), _mm512_shuffle_i64x2(a, b, 0xEE));
        const __m512i cd = _mm512_min_epu8(_mm512_shuffle_i64x2(c, d, 0x44), _mm512_shuffle_i64x2(c, d, 0xEE));
        __m512i m = _mm512_min_epu8(_mm512_shuffle_i64x2(ab, cd, 0x88), _mm512_shuffle_i64x2(ab, cd, 0xDD));
        m = _mm512_min_epu8(m, _mm512_bsrli_epi128(m, 8));
        m = _mm512_min_epu8(m, _mm512_srli_epi64(m, 32));
        m = _mm512_min_epu8(m, _mm512_srli_epi32(m, 16));
        m = _mm512_min_epu8(m, _mm512_srli_epi16(m, 8));
        const __m512i splat = _mm512_shuffle_epi8(m, _mm512_setzero_si512());
        out[0] = _mm512_shuffle_i64x2(splat, splat, 0x00);
        out[1] = _mm512_shuffle_i64x2(splat, splat, 0x55);
        out[2] = _mm512_shuffle_i64x2(splat, splat, 0xAA);
        out[3] = _mm512_shuffle_i64x2(splat, splat, 0xFF);
    }
    static void widen(T a, U& lo, U& hi) {
        lo = _mm512_cvtepu8_epi16(_mm512_castsi512_si256(a));
        hi = _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(a, 1));
    }
    static U add16(U a, U b) { return _mm512_add_epi16(a, b); }
    static U load16(const uint16_t* p) { return _mm512_loadu_si512(p); }
    static void store16(uint16_t* p, U u) { _mm512_storeu_si512(p, u); }
    static U set1_16(uint16_t v) { return _mm512_set1_epi16(int16_t(v)); }
    static U min16(U a, U b) { return _mm512_min_epu16(a, b); }
    static U or16(U a, U b) { return _mm512_or_si512(a, b); }
    static uint16_t hmin16(U a) {
        return horizontal_min_u16(_mm256_min_epu16(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1)));
    }
    static int first_eq16(U a, uint16_t value) {
        const uint32_t m = _mm512_cmpeq_epi16_mask(a, set1_16(value));
        return m ? __builtin_ctz(m) : -1;
    }
    static void keep_lower_or_equal16(U s, U index, uint16_t* min, uint16_t* arg) {
        const __mmask32 lower = _mm512_cmple_epu16_mask(s, load16(min));
        _mm512_mask_storeu_epi16(min, lower, s);
        _mm512_mask_storeu_epi16(arg, lower, index);
    }
    static void stream16(uint16_t* p, U u) { _mm512_stream_si512((__m512i*)p, u); }
    static void fence() { _mm_sfence(); }
    static int first_eq(T a, uint8_t value) {
        const uint64_t m = _mm512_cmpeq_epi8_mask(a, set1(value));
        return m ? __builtin_ctzll(m) : -1;
    }
    static void keep_lower_or_equal(T s, T index, uint8_t* min, uint8_t* arg) {
        const __mmask64 lower = _mm512_cmple_epu8_mask(s, load(min));
        _mm512_mask_storeu_epi8(min, lower, s);
        _mm512_mask_storeu_epi8(arg, lower, index);
    }
    static T set_where_less(T acc, T a, T b, T bits) {
        return _mm512_mask_add_epi8(acc, _mm512_cmplt_epu8_mask(a, b), acc, bits);  // add = or here
    }
    static bool any_lt(T a, T b) { return _mm512_cmplt_epu8_mask(a, b) != 0; }
};
#include "sgm_kernels.hpp"

// cost_row_avx2 on 64 lanes, with the byte popcount of AVX-512 BITALG. kCensusBytes
// > 0 fixes the census size at compile time (0: a.census_bytes).
template <int kCensusBytes>
void cost_row_for(const CostRowArgs& a) {
    const int census_bytes = kCensusBytes > 0 ? kCensusBytes : a.census_bytes;
    const __m512i max_cost = _mm512_set1_epi8(char(kSgmMaxCost));
    const __m512i weight = _mm512_set1_epi16(int16_t(a.bt_weight_q));
    const __m512i zero = _mm512_setzero_si512();
    // Locals, so the stores to the cost row cannot make the compiler reload them.
    const uint8_t* left_planes[8];
    const uint8_t* right_planes[8];
    for (int k = 0; k < census_bytes; ++k)
        left_planes[k] = a.left_planes[k], right_planes[k] = a.right_planes[k];
    const bool bt = a.bt_weight_q > 0;
    const int padded_d = a.padded_d;
    for (int x = a.x_begin; x < a.width; ++x) {
        const int j0 = a.width - 1 - x + a.min_disparity;
        uint8_t* out = a.cost + size_t(x) * size_t(padded_d);
        __m512i left_bytes[8];
        for (int k = 0; k < census_bytes; ++k)
            left_bytes[k] = _mm512_set1_epi8(char(left_planes[k][x]));
        for (int i = 0; i < padded_d; i += 64) {
            __m512i c = zero;
            for (int k = 0; k < census_bytes; ++k) {
                const __m512i r = _mm512_loadu_si512(right_planes[k] + j0 + i);
                c = _mm512_add_epi8(c, _mm512_popcnt_epi8(_mm512_xor_si512(left_bytes[k], r)));
            }
            if (bt) {
                const __m512i il = _mm512_set1_epi8(char(a.left_grey[x]));
                const __m512i lmin = _mm512_set1_epi8(char(a.left_min[x]));
                const __m512i lmax = _mm512_set1_epi8(char(a.left_max[x]));
                const __m512i ir = _mm512_loadu_si512(a.right_grey + j0 + i);
                const __m512i rmin = _mm512_loadu_si512(a.right_min + j0 + i);
                const __m512i rmax = _mm512_loadu_si512(a.right_max + j0 + i);
                const __m512i d_left =
                    _mm512_max_epu8(_mm512_subs_epu8(il, rmax), _mm512_subs_epu8(rmin, il));
                const __m512i d_right =
                    _mm512_max_epu8(_mm512_subs_epu8(ir, lmax), _mm512_subs_epu8(lmin, ir));
                const __m512i bt = _mm512_min_epu8(d_left, d_right);
                // unpack and packus both work per 128-bit lane, so the order survives.
                const __m512i lo = _mm512_srli_epi16(
                    _mm512_mullo_epi16(_mm512_unpacklo_epi8(bt, zero), weight), 4);
                const __m512i hi = _mm512_srli_epi16(
                    _mm512_mullo_epi16(_mm512_unpackhi_epi8(bt, zero), weight), 4);
                c = _mm512_min_epu8(_mm512_adds_epu8(c, _mm512_packus_epi16(lo, hi)), max_cost);
            }
            // A census alone counts at most 62 bits: below the clamp already.
            _mm512_storeu_si512(out + i, c);
        }
    }
}

void cost_row(const CostRowArgs& a) {
    switch (a.census_bytes) {  // 5x5 -> 3, 5x7 / 7x5 -> 5, 7x7 / 9x5 -> 6, 9x7 -> 8
        case 3: return cost_row_for<3>(a);
        case 5: return cost_row_for<5>(a);
        case 6: return cost_row_for<6>(a);
        case 8: return cost_row_for<8>(a);
        default: return cost_row_for<0>(a);
    }
}
}  // namespace avx512
#pragma GCC diagnostic pop
#pragma GCC pop_options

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

// Invalidates the 4-connected segments (neighbours connect when both are valid and
// differ by <= max_diff) that have fewer than min_size pixels.
//
// Bands of rows are labelled in parallel: a row-major scan gives each pixel a
// provisional label (its left or upper neighbour's when connected, a new one
// otherwise, from the band's own range, which starts at its first pixel index + 1),
// merging the two labels when both neighbours connect (union-find; the larger root is
// linked below the smaller, so parent[l] <= l always), and counts the pixels of each
// label run by run (one increment per pixel would chain through memory). The band
// seams are then merged, every label resolved to its root in one forward pass, the
// counts added up per root, and each label marked for removal or not; then the
// small segments are cleared band by band. The segments, and so the result, do not
// depend on the band split.
void remove_small_segments(float* disparity, size_t stride, float* confidence,
                           size_t confidence_stride, int width, int height, int min_size,
                           float max_diff, int threads, std::vector<int32_t>& labels,
                           std::vector<int32_t>& parent, std::vector<int32_t>& used,
                           std::vector<int32_t>& count) {
    const size_t w = size_t(width), n = w * size_t(height);
    const int bands = stripe_count(height);
    auto first_row = [&](int b) { return band_begin(b, bands, height); };
    auto first_label = [&](int b) { return int32_t(size_t(first_row(b)) * w) + 1; };
    labels.resize(n);
    parent.resize(n + 1);
    used.resize(size_t(bands));  // labels used by band b: [first_label(b), used[b])
    count.resize(n + 1);
    parent[0] = 0;  // label 0: invalid pixel
    auto root = [&](int32_t l) {
        while (parent[l] != l) l = parent[l] = parent[parent[l]];  // path halving
        return l;
    };
    auto join = [&](int32_t a, int32_t b) {
        a = root(a), b = root(b);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
    };
    auto connected = [&](float a, float b) { return std::fabs(a - b) <= max_diff; };

    parallel_for(bands, threads, [&](int b) {
        const int y0 = first_row(b), y1 = first_row(b + 1);
        int32_t next = first_label(b);
        int32_t* const size = count.data();
        for (int y = y0; y < y1; ++y) {
            const float* row = disparity + size_t(y) * stride;
            const float* up = y > y0 ? row - stride : nullptr;
            int32_t* label = &labels[size_t(y) * w];
            const int32_t* label_up = up ? label - w : nullptr;
            int32_t run_label = 0, run_length = 0;  // the current run of one label
            for (int x = 0; x < width; ++x) {
                const float v = row[x];
                const bool left = x > 0 && label[x - 1] != 0 && connected(row[x - 1], v);
                if (v != 0.0f && left) {
                    label[x] = label[x - 1];
                    ++run_length;
                    if (up && label_up[x] != 0 && label_up[x] != label[x] && connected(up[x], v))
                        join(label[x], label_up[x]);
                    continue;
                }
                if (run_label != 0) size[run_label] += run_length;
                run_length = 1;
                if (v == 0.0f) {
                    label[x] = 0;
                } else if (up && label_up[x] != 0 && connected(up[x], v)) {
                    label[x] = label_up[x];
                } else {
                    parent[next] = next;
                    size[next] = 0;
                    label[x] = next++;
                }
                run_label = label[x];
            }
            if (run_label != 0) size[run_label] += run_length;
        }
        used[size_t(b)] = next;
    });
    for (int b = 1; b < bands; ++b) {
        const int y = first_row(b);
        const float* row = disparity + size_t(y) * stride;
        const int32_t* label = &labels[size_t(y) * w];
        for (int x = 0; x < width; ++x)
            if (label[x] != 0 && label[x - int(w)] != 0 && connected(row[x - stride], row[x]))
                join(label[x], label[x - int(w)]);
    }
    // Labels ascend with the bands and parent[l] <= l, so one forward pass leaves every
    // label pointing at its root; then each root collects the counts of its labels.
    for (int b = 0; b < bands; ++b)
        for (int32_t l = first_label(b); l < used[size_t(b)]; ++l) {
            parent[l] = parent[parent[l]];
            if (parent[l] != l) count[parent[l]] += count[l];
        }
    // parent[] is not needed as such any more: it now says, per label, whether its
    // segment is removed (1) or kept (0; label 0, the invalid pixels, too).
    for (int b = 0; b < bands; ++b)
        for (int32_t l = first_label(b); l < used[size_t(b)]; ++l)
            parent[l] = count[parent[l]] < min_size;
    parallel_for(bands, threads, [&](int b) {
        for (int y = first_row(b); y < first_row(b + 1); ++y) {
            float* row = disparity + size_t(y) * stride;
            float* conf = confidence ? confidence + size_t(y) * confidence_stride : nullptr;
            const int32_t* label = &labels[size_t(y) * w];
            for (int x = 0; x < width; ++x) {
                if (!parent[label[x]]) continue;
                row[x] = 0.0f;
                if (conf) conf[x] = 0.0f;
            }
        }
    });
}

}  // namespace

void census_byte_planes(const uint8_t* image, size_t stride, int width, int height, int cw,
                        int ch, int y_begin, int y_end, bool reverse, size_t plane_row_length,
                        uint8_t* planes, size_t plane_size, SgmIsa isa) {
    const auto census = isa == SgmIsa::kAvx512 ? avx512::census_planes
                        : isa == SgmIsa::kAvx2 ? avx2::census_planes
                                               : portable::census_planes;
    census(image, stride, width, height, cw, ch, y_begin, y_end, reverse, plane_row_length,
           planes, plane_size);
}

void remove_small_segments(std::vector<float>& disparity, int width, int height, int min_size,
                           float max_diff, int threads) {
    std::vector<int32_t> labels, parent, used, count;
    remove_small_segments(disparity.data(), size_t(width), nullptr, 0, width, height, min_size,
                          max_diff, threads, labels, parent, used, count);
}

std::vector<float> median3_filter(const std::vector<float>& image, int width, int height,
                                  SgmIsa isa) {
    const size_t padded_w = size_t(width) + 2;
    std::vector<float> padded(padded_w * size_t(height + 2) + 16, 0.0f);
    for (int y = 0; y < height; ++y)
        std::memcpy(&padded[size_t(y + 1) * padded_w + 1], &image[size_t(y) * width],
                    size_t(width) * sizeof(float));
    std::vector<float> out = image;
    const auto median3 = isa == SgmIsa::kAvx512 ? avx512::median3_rows
                         : isa == SgmIsa::kAvx2 ? avx2::median3_rows
                                                : portable::median3_rows;
    median3(padded.data(), width, height, 0, height, out.data(), size_t(width));
    return out;
}

bool sgm_avx2_supported() { return __builtin_cpu_supports("avx2"); }
bool sgm_avx512_supported() {
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512bitalg") && __builtin_cpu_supports("avx512vbmi");
}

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
    if (p.paths != 3 && p.paths != 4 && p.paths != 5 && p.paths != 8 && p.paths != 16)
        throw Error(kInvalidArgument,
                    "sgm.paths = " + std::to_string(p.paths) + " must be 3, 4, 5, 8 or 16");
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
    const size_t dp = size_t(round_up(p.num_disparities, 64));
    const int stripes = stripe_count(height);
    const size_t out_rows = size_t((height + stripes - 1) / stripes);
    const size_t active = size_t(std::min(p.threads, stripes));
    const size_t census_bytes = size_t((p.census_width * p.census_height - 1 + 7) / 8);
    const size_t right_w = w + p.min_disparity + dp + 32;
    const size_t dirs = p.paths <= 4 ? 1 : p.paths == 16 ? 7 : 3;
    const size_t slots = p.paths == 16 ? 3 : 2;
    const bool one_sweep = single_sweep(p.paths);
    const size_t volume_rows = one_sweep ? 0 : out_rows;  // one sweep: no S volume
    const size_t per_stripe = volume_rows * w * dp * 2 + 64 +                      // S
                              (dirs * slots + 1) * (w + 2 * kGuardPixels) * (dp + 64) + 64 +  // L' rows
                              w * dp * (one_sweep ? 4 : 3) +                      // C, S rows
                              (dirs + 2) * w + dp +                               // P2, mask
                              right_w * 6 + w * 10 + 4 * dp + 3;                  // WTA rows
    const size_t shared = census_bytes * size_t(height) * (w + right_w) +  // census planes
                          (p.bt_weight > 0.0f ? size_t(height) * (2 * w + 3 * right_w) : 0) +  // BT
                          w * size_t(height) * (sizeof(float) + 3 * sizeof(int32_t));  // post
    return active * per_stripe + shared;
}

SgmMatcher::SgmMatcher(const SgmParams& p) : params_(p) {
    validate_sgm_params(p, 1, 1);
    isa_ = sgm_avx512_supported() ? SgmIsa::kAvx512
           : sgm_avx2_supported() ? SgmIsa::kAvx2
                                  : SgmIsa::kPortable;
}

void SgmMatcher::set_isa(SgmIsa isa) {
    if (isa == SgmIsa::kAvx2 && !sgm_avx2_supported())
        throw Error(kUnsupported, "sgm: the AVX2 kernels were requested but this CPU lacks AVX2");
    if (isa == SgmIsa::kAvx512 && !sgm_avx512_supported())
        throw Error(kUnsupported,
                    "sgm: the AVX-512 kernels were requested but this CPU lacks AVX-512BW/BITALG/VBMI");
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
    padded_d_ = round_up(p.num_disparities, 64);
    census_bytes_ = (p.census_width * p.census_height - 1 + 7) / 8;
    const size_t w = size_t(width), h = size_t(height);
    const size_t right_w = w + size_t(p.min_disparity) + size_t(padded_d_) + 32;

    // Census planes (right rows reversed and zero padded past the left image edge;
    // those lanes are overwritten with the maximum cost later). Every byte is written
    // by the census tasks below, so no clearing here.
    left_planes_.resize(size_t(census_bytes_) * h * w);
    right_planes_.resize(size_t(census_bytes_) * h * right_w);
    const bool use_bt = p.bt_weight > 0.0f;
    const size_t bt_size = use_bt ? h : 0;
    left_image_ = left;
    left_image_stride_ = left_stride;
    left_bt_min_.assign(bt_size * w, 0);
    left_bt_max_.assign(bt_size * w, 0);
    right_grey_rev_.assign(bt_size * right_w, 0);
    right_bt_min_rev_.assign(bt_size * right_w, 0);
    right_bt_max_rev_.assign(bt_size * right_w, 0);
    const auto census = isa_ == SgmIsa::kAvx512 ? avx512::census_planes
                        : isa_ == SgmIsa::kAvx2 ? avx2::census_planes
                                                : portable::census_planes;
    const auto median3 = isa_ == SgmIsa::kAvx512 ? avx512::median3_rows
                         : isa_ == SgmIsa::kAvx2 ? avx2::median3_rows
                                                 : portable::median3_rows;
    constexpr int kRowsPerTask = 16;
    const int row_tasks = (height + kRowsPerTask - 1) / kRowsPerTask;
    parallel_for(row_tasks, p.threads, [&](int task) {
        const int y0 = task * kRowsPerTask, y1 = std::min(height, y0 + kRowsPerTask);
        census(left, left_stride, width, height, p.census_width, p.census_height,
                           y0, y1, false, w, left_planes_.data(), h * w);
        census(right, right_stride, width, height, p.census_width, p.census_height,
                           y0, y1, true, right_w, right_planes_.data(), h * right_w);
        for (int k = 0; k < census_bytes_; ++k)
            for (int y = y0; y < y1; ++y)
                std::memset(&right_planes_[(size_t(k) * h + size_t(y)) * right_w + w], 0, right_w - w);
        if (!use_bt) return;
        std::vector<uint8_t> lo(w), hi(w);
        for (int y = y0; y < y1; ++y) {
            const uint8_t* l = left + size_t(y) * left_stride;
            const uint8_t* r = right + size_t(y) * right_stride;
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

    // The median works on a copy with a border of invalid (0) pixels and a block of
    // slack at the end; each stripe task copies its rows in while they are in cache.
    const size_t padded_w = w + 2;
    if (p.median3) {
        scratch_.resize(padded_w * (h + 2) + 16);
        std::fill_n(scratch_.begin(), padded_w, 0.0f);
        std::fill(scratch_.begin() + (h + 1) * padded_w, scratch_.end(), 0.0f);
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
        {
            std::lock_guard<std::mutex> lock(buffers_mutex);
            free_buffers.push_back(slot);
        }
        if (!p.median3) return;
        for (int y = band_begin(stripe, stripes, height); y < band_begin(stripe + 1, stripes, height); ++y) {
            float* row = &scratch_[size_t(y + 1) * padded_w];
            row[0] = row[w + 1] = 0.0f;
            std::memcpy(row + 1, disparity + size_t(y) * disparity_stride, w * sizeof(float));
        }
    });

    // Post-processing on the whole image (needs neighbours across stripe seams).
    if (p.median3) {
        parallel_for(row_tasks, p.threads, [&](int task) {
            const int y0 = task * kRowsPerTask, y1 = std::min(height, y0 + kRowsPerTask);
            median3(scratch_.data(), width, height, y0, y1, disparity, disparity_stride);
            if (!confidence) return;
            // A pixel the median filled takes the lowest confidence of its valid window.
            for (int y = y0; y < y1; ++y)
                for (int x = 0; x < width; ++x) {
                    if (scratch_[size_t(y + 1) * padded_w + size_t(x) + 1] != 0.0f ||
                        disparity[size_t(y) * disparity_stride + size_t(x)] == 0.0f)
                        continue;
                    float lowest = 1.0f;
                    for (int wy = std::max(0, y - 1); wy <= std::min(height - 1, y + 1); ++wy)
                        for (int wx = std::max(0, x - 1); wx <= std::min(width - 1, x + 1); ++wx)
                            if (scratch_[size_t(wy + 1) * padded_w + size_t(wx) + 1] != 0.0f)
                                lowest = std::min(lowest, confidence[size_t(wy) * confidence_stride + size_t(wx)]);
                    confidence[size_t(y) * confidence_stride + size_t(x)] = lowest;
                }
        });
    }
    if (p.segment_min_size > 0)
        remove_small_segments(disparity, disparity_stride, confidence, confidence_stride, width,
                              height, p.segment_min_size, p.segment_max_diff, p.threads,
                              segment_labels_, segment_parent_, segment_used_, segment_count_);
}

void SgmMatcher::run_stripe(int stripe, int num_stripes, StripeBuffers& buf, float* disparity,
                            size_t disparity_stride, float* confidence,
                            size_t confidence_stride) {
    const SgmParams& p = params_;
    const int W = width_, H = height_, Dp = padded_d_, D = p.num_disparities;
    const int min_d = p.min_disparity;
    const size_t w = size_t(W);
    const size_t right_w = w + size_t(min_d) + size_t(Dp) + 32;
    const int out_begin = band_begin(stripe, num_stripes, H);
    const int out_end = band_begin(stripe + 1, num_stripes, H);
    const int row_begin = std::max(0, out_begin - kSgmWarmupRows);
    const int row_end = std::min(H, out_end + kSgmWarmupRows);
    const size_t cells = w * size_t(Dp);  // per row
    const size_t out_rows = size_t(out_end - out_begin);
    const size_t pixel_stride = size_t(Dp) + 64;
    const size_t row_bytes = (w + 2 * kGuardPixels) * pixel_stride;
    const bool avx2 = isa_ != SgmIsa::kPortable;  // cost kernel
    // Columns left of the first full-range column are invalid unless match_left_strip;
    // the sweeps start kSgmWarmupCols before it so the paths from the left have warmed up.
    const int x_begin =
        p.match_left_strip ? 0 : std::clamp(min_d + D - 1 - kSgmWarmupCols, 0, W);
    const bool padded = D != Dp;
    // The single sweep (3 or 5 paths) keeps S in 8 bits, the two-sweep path sets in 16.
    const bool bytes_sum = single_sweep(p.paths);
    auto aggregate_kernel = [&](int dirs, bool trailing) {
        return isa_ == SgmIsa::kAvx512 ? avx512::aggregate_row_for(Dp, padded, bytes_sum, dirs, trailing)
               : isa_ == SgmIsa::kAvx2 ? avx2::aggregate_row_for(Dp, padded, bytes_sum, dirs, trailing)
                                       : portable::aggregate_row_for(Dp, padded, bytes_sum, dirs, trailing);
    };

    const std::vector<Direction> down = downward_directions(p.paths);
    const int num_dirs = int(down.size());
    const int slots = p.paths == 16 ? 3 : 2;  // path rows y, y - 1 (, y - 2)
    // S of the top-down sweep for the output rows; C is computed per row in each sweep
    // (cheaper than streaming a stored volume through memory twice), and the complete
    // S of one row lands in a row buffer that stays in cache for the WTA.
    // (64-byte aligned, as the streaming stores of the top-down sweep need.)
    buf.sum.resize(bytes_sum ? 0 : out_rows * cells);
    uint16_t* const sum_base = buf.sum.data();
    buf.cost_row.resize(cells);
    if (!bytes_sum) buf.sum_row.resize(cells);
    buf.p2.resize(size_t(num_dirs + 1) * w);
    buf.trail_p2.resize(w);
    buf.pad_mask.assign(size_t(Dp), 0);
    std::fill(buf.pad_mask.begin() + D, buf.pad_mask.end(), 0xFF);
    // num_dirs x slots ring rows and one zero row (the predecessor outside the stripe).
    // Set up once per geometry: a sweep writes every lane it later reads, except those
    // of the guards, the zero row and the columns left of x_begin, which it never writes.
    const size_t path_row_count = size_t(num_dirs * slots + 1);
    const std::vector<size_t> geometry = {path_row_count, row_bytes, size_t(Dp), w, size_t(x_begin)};
    uint8_t* slots_begin = buf.path_rows.data() + kPathRowLead;
    if (buf.path_rows_geometry != geometry) {
        buf.path_rows.assign(kPathRowLead + path_row_count * row_bytes, 0xFF);
        slots_begin = buf.path_rows.data() + kPathRowLead;
        for (size_t r = 0; r < path_row_count; ++r)
            for (size_t px = 0; px < w + 2 * kGuardPixels; ++px)
                if (r + 1 == path_row_count || px < kGuardPixels || px >= w + kGuardPixels)
                    std::memset(slots_begin + r * row_bytes + px * pixel_stride, 0, size_t(Dp));
        buf.path_rows_geometry = geometry;
    }
    auto lanes_of_row = [&](size_t row) {
        return slots_begin + row * row_bytes + kGuardPixels * pixel_stride;
    };
    uint8_t* const zero_row = lanes_of_row(path_row_count - 1);
    auto ring_row = [&](int dir, int y) { return lanes_of_row(size_t(dir * slots + y % slots)); };
    // Row arrays of the WTA, padded for finish_row's blocks (no winner there).
    const size_t padded_w = size_t(round_up(W, 16));
    buf.best.assign(padded_w, -1);
    buf.best_cost.resize(padded_w);
    buf.second_cost.resize(padded_w);
    buf.below_cost.resize(padded_w);
    buf.above_cost.resize(padded_w);
    buf.right_best.resize(padded_w);

    std::vector<const uint8_t*> left_planes(census_bytes_), right_planes(census_bytes_);
    auto compute_cost_row = [&](int y, uint8_t* dst) {
        for (int k = 0; k < census_bytes_; ++k) {
            left_planes[k] = &left_planes_[(size_t(k) * H + y) * w];
            right_planes[k] = &right_planes_[(size_t(k) * H + y) * right_w];
        }
        const bool bt = p.bt_weight > 0.0f;
        const size_t li = bt ? size_t(y) * w : 0, ri = bt ? size_t(y) * right_w : 0;
        CostRowArgs a{left_planes.data(), right_planes.data(), census_bytes_,
                      bt ? left_image_ + size_t(y) * left_image_stride_ : nullptr, bt ? &left_bt_min_[li] : nullptr,
                      bt ? &left_bt_max_[li] : nullptr, bt ? &right_grey_rev_[ri] : nullptr,
                      bt ? &right_bt_min_rev_[ri] : nullptr,
                      bt ? &right_bt_max_rev_[ri] : nullptr,
                      bt ? int(std::lround(p.bt_weight * 16.0f)) : 0, x_begin, W, min_d, Dp, dst};
        if (isa_ == SgmIsa::kAvx512) avx512::cost_row(a);
        else if (avx2) cost_row_avx2(a);
        else cost_row_portable(a);
        // Disparities whose right pixel is outside the image get the maximum cost,
        // padding lanes 255 (their L then saturates and never wins).
        for (int x = x_begin; x < W; ++x) {
            uint8_t* c = dst + size_t(x) * Dp;
            const int first_outside = std::max(0, x - min_d + 1);
            if (first_outside < D) std::memset(c + first_outside, kSgmMaxCost, size_t(D - first_outside));
            if (padded) std::memset(c + D, 0xFF, size_t(Dp - D));
        }
        return static_cast<const uint8_t*>(dst);
    };
    // P2 at the columns [x_begin, W) of row y along direction d (predecessor
    // (x - dx, y - dy)); plain P2 where the predecessor lies outside the sweep.
    const uint8_t* grey = left_image_;
    const size_t grey_stride = left_image_stride_;
    const auto adaptive_p2 = isa_ == SgmIsa::kAvx512 ? avx512::adaptive_p2_row
                             : isa_ == SgmIsa::kAvx2 ? avx2::adaptive_p2_row
                                                     : portable::adaptive_p2_row;
    auto p2_along = [&](int y, Direction d, uint8_t* out) {
        const int py = y - d.dy;
        // Columns whose predecessor column is inside the image.
        const int lo = std::max(x_begin, d.dx), hi = std::min(W, W + d.dx);
        if (!p.p2_adaptive || py < row_begin || py >= row_end || lo >= hi) {
            std::memset(out + x_begin, p.p2, size_t(W - x_begin));
            return;
        }
        std::memset(out + x_begin, p.p2, size_t(lo - x_begin));
        std::memset(out + hi, p.p2, size_t(W - hi));
        adaptive_p2(grey + size_t(y) * grey_stride + lo, grey + size_t(py) * grey_stride + (lo - d.dx), hi - lo, p.p1,
                    p.p2, out + lo);
    };
    // P2 of the first `dirs` non-horizontal paths and (at index dirs) the horizontal
    // one at every pixel of row y; `down_sweep` selects the direction set.
    auto fill_p2 = [&](int y, bool down_sweep, int dirs) {
        for (int k = 0; k <= dirs; ++k) {
            const Direction d = k < dirs ? Direction{down[k].dx, down_sweep ? down[k].dy : -down[k].dy}
                                         : Direction{down_sweep ? 1 : -1, 0};
            p2_along(y, d, &buf.p2[size_t(k) * w]);
        }
    };
    // One row of a sweep: the horizontal path (left to right when down_sweep, else right
    // to left) and the first `dirs` non-horizontal paths of that sweep.
    auto aggregate_sweep_row = [&](int y, bool down_sweep, int dirs, const uint8_t* cost,
                                   SumMode mode, void* sum, const void* sum_in,
                                   const uint8_t* trail_cost = nullptr,
                                   void* trail_sum = nullptr, const WtaU8* wta = nullptr,
                                   const WtaU16* wta16 = nullptr) {
        fill_p2(y, down_sweep, dirs);
        AggregateRow a{};
        a.cost = cost;
        a.x_begin = x_begin;
        a.width = W;
        a.pixel_stride = pixel_stride;
        a.num_dirs = dirs;
        for (int k = 0; k < dirs; ++k) {
            const int py = down_sweep ? y - down[k].dy : y + down[k].dy;
            a.pred[k] = py >= row_begin && py < row_end ? ring_row(k, py) : zero_row;
            a.pred_dx[k] = down[k].dx;
            a.out[k] = ring_row(k, y);
        }
        for (int k = 0; k <= dirs; ++k) a.p2[k] = &buf.p2[size_t(k) * w];
        a.p1 = p.p1;
        a.reverse = !down_sweep;
        a.sum_mode = mode;
        a.sum = sum;
        a.sum_in = sum_in;
        a.pad_mask = buf.pad_mask.data();
        a.trail_cost = trail_cost;
        a.trail_p2 = buf.trail_p2.data();
        a.trail_sum = trail_sum;
        a.wta = wta;
        a.wta16 = wta16;
        aggregate_kernel(dirs, trail_cost != nullptr)(a);
    };

    const bool full_strip = p.match_left_strip;
    // The WTA runs inside the aggregation (see WtaRow), in the width of S: 8-bit for the
    // single sweep, 16-bit for the two. Its masks: all ones past a pixel's lanes from
    // exclude.data() + Dp - lanes on, and around lane i from window.data() + Dp + 1 - i on.
    auto make_wta = [&](auto& exclude, auto& window, auto& right_min, auto& right_arg,
                        const uint16_t* unique_bound) {
        using S = typename std::decay_t<decltype(exclude)>::value_type;
        exclude.assign(size_t(2 * Dp), 0);
        std::fill(exclude.begin() + Dp, exclude.end(), S(~S(0)));
        window.assign(size_t(2 * Dp + 3), 0);
        std::fill(window.begin() + Dp, window.begin() + Dp + 3, S(~S(0)));
        right_min.resize(right_w);
        right_arg.resize(right_w);
        return WtaRow<S>{W, D, min_d, full_strip, exclude.data(), window.data(),
                         right_min.data(), right_arg.data(), buf.best.data(),
                         buf.best_cost.data(), buf.second_cost.data(), buf.below_cost.data(),
                         buf.above_cost.data(), unique_bound};
    };
    WtaU8 wta8{};
    WtaU16 wta16{};
    if (bytes_sum) {
        // The smallest second best that passes the uniqueness test for each best S (the
        // same float comparison as finish_row's; 256: none; 0 without the test).
        // The bound never decreases with the best S, so one scan finds them all.
        buf.unique_bound.resize(256);
        int bound = 0;
        for (int best = 0; best < 256; ++best) {
            if (p.uniqueness_ratio > 0.0f)
                while (bound < 256 && float(best) > (1.0f - p.uniqueness_ratio) * float(bound)) ++bound;
            buf.unique_bound[size_t(best)] = uint16_t(bound);
        }
        wta8 = make_wta(buf.exclude, buf.window, buf.right_min8, buf.right_arg8,
                        confidence ? nullptr : buf.unique_bound.data());
    } else {
        wta16 = make_wta(buf.exclude16, buf.window16, buf.right_min, buf.right_arg, nullptr);
    }
    // Before the aggregation call that completes a row's S: no right-image match yet.
    auto reset_wta = [&](const auto& wta, auto no_match) {
        std::fill_n(wta.right_min, right_w, no_match);
        std::fill_n(wta.right_arg, right_w, decltype(no_match)(0));
        std::fill(buf.best.begin(), buf.best.begin() + x_begin, int16_t(-1));
    };
    // Uniqueness, sub-pixel and left-right check of output row y from its WTA; the
    // right image's winners are uint16_t or, for the single sweep, uint8_t.
    const auto finish_kernel = isa_ == SgmIsa::kAvx512 ? avx512::finish_row
                               : isa_ == SgmIsa::kAvx2 ? avx2::finish_row
                                                       : portable::finish_row;
    auto finish_row = [&](int y, const auto* right_arg) {
        for (int x = 0; x < W; ++x) {
            const int i = buf.best[x];
            buf.right_best[x] = i >= 0 ? int16_t(right_arg[size_t(W - 1 - (x - min_d - i))]) : int16_t(0);
        }
        const FinishRow a{buf.best.data(), buf.best_cost.data(), buf.second_cost.data(),
                          buf.below_cost.data(), buf.above_cost.data(), buf.right_best.data(),
                          W, min_d, D, p.uniqueness_ratio, p.lr_check, p.lr_max_diff, p.subpixel,
                          disparity + size_t(y) * disparity_stride,
                          confidence ? confidence + size_t(y) * confidence_stride : nullptr};
        finish_kernel(a);
    };

    if (bytes_sum) {
        // One top-down sweep: left to right and the paths from above (one or three); the
        // right to left path of each output row runs fused with the next row's, and S
        // never leaves the two row buffers.
        buf.cost_row.resize(2 * cells);
        buf.sum_row8.resize(2 * cells);
        auto cost_of = [&](int y) { return buf.cost_row.data() + size_t(y & 1) * cells; };
        auto sum_of = [&](int y) { return buf.sum_row8.data() + size_t(y & 1) * cells; };
        auto fill_trail_p2 = [&](int y) { p2_along(y, Direction{-1, 0}, buf.trail_p2.data()); };
        for (int y = row_begin; y < out_end; ++y) {
            const bool output = y >= out_begin;
            const bool trail = y - 1 >= out_begin;
            if (trail) {
                fill_trail_p2(y - 1);
                reset_wta(wta8, uint8_t(0xFF));
            }
            aggregate_sweep_row(y, true, num_dirs, compute_cost_row(y, cost_of(y)),
                                output ? SumMode::kStore : SumMode::kNone, sum_of(y), nullptr,
                                trail ? cost_of(y - 1) : nullptr, trail ? sum_of(y - 1) : nullptr,
                                trail ? &wta8 : nullptr);
            if (trail) finish_row(y - 1, buf.right_arg8.data());
        }
        const int last = out_end - 1;
        reset_wta(wta8, uint8_t(0xFF));
        aggregate_sweep_row(last, false, 0, cost_of(last), SumMode::kAdd, sum_of(last), sum_of(last),
                            nullptr, nullptr, &wta8);
        finish_row(last, buf.right_arg8.data());
        return;
    }

    // Top-down sweep from the first warm-up row to the last output row.
    for (int y = row_begin; y < out_end; ++y) {
        const bool output = y >= out_begin;
        aggregate_sweep_row(y, true, num_dirs, compute_cost_row(y, buf.cost_row.data()),
                            output ? SumMode::kStream : SumMode::kNone,
                            output ? sum_base + size_t(y - out_begin) * cells : nullptr, nullptr);
    }

    // Bottom-up sweep from the last warm-up row; then each output row is complete.
    for (int y = row_end - 1; y >= out_begin; --y) {
        const bool output = y < out_end;
        if (output) reset_wta(wta16, kNoRightMatch);
        aggregate_sweep_row(y, false, num_dirs, compute_cost_row(y, buf.cost_row.data()),
                            output ? SumMode::kAdd : SumMode::kNone, buf.sum_row.data(),
                            output ? sum_base + size_t(y - out_begin) * cells : nullptr,
                            nullptr, nullptr, nullptr, output ? &wta16 : nullptr);
        if (output) finish_row(y, buf.right_arg.data());
    }
}

}  // namespace sgg::detail
