// Semi-Global Matching (Hirschmüller 2008) on rectified 8-bit grey pairs: the depth
// a stereo sensor such as the rc_visard delivers.
//
// Pipeline: census transform (window census_width x census_height, bit = neighbour
// darker than centre) -> matching cost C(x, d) = Hamming distance, optionally plus
// bt_weight x Birchfield–Tomasi intensity dissimilarity -> aggregation along 4, 5, 8
// or 16 paths with penalties P1 / P2 -> winner-takes-all, uniqueness ratio, equiangular
// (V-shaped) sub-pixel fit, left-right check (right disparities from the same aggregated volume)
// -> optional 3x3 median (which also closes pinholes, see median3_rows) -> small-segment
// removal.
//
// Paths and sweeps: 4, 8 and 16 paths run as two sweeps per stripe: top-down (left to
// right plus the paths from above), storing their sum S_down for the output rows, then
// bottom-up (right to left plus the paths from below) adding to it row by row, after
// which each row's S is complete. 3 paths (OpenCV
// SGBM_3WAY's set: left to right, up, right to left) and 5 (SGBM's: those and up-left,
// up-right) need one top-down sweep only and no stored S, the right to left path of a
// row running fused with the next row's sweep: the fast choices (~2.7x and ~2.2x faster
// than 8 at VGA, a little less accurate; see bench_sgm). In every mode the WTA runs
// inside the aggregation kernel on each pixel whose S it completes (right to left).
// Each sweep processes whole rows (one call per row; the horizontal paths live in
// registers), the cost row is recomputed per sweep. Columns left of the first
// full-range one (min_disparity + num_disparities - 1) are only swept from
// kSgmWarmupCols before it on, unless match_left_strip.
//
// Cost scale: C = min(63, hamming + floor(bt * round(16·bt_weight) / 16)), so a 9x7
// census gives 0..62 (a 5x5 one 0..24). Path costs are saturating uint8 with the
// per-pixel minimum subtracted (L' = L - min_d L, which changes neither argmin nor
// cost differences), so L' <= 63 + P2 <= 255 requires P2 <= 192. The sum S over the
// paths is uint16 (<= 16 * 255) for the two sweeps; the single sweeps keep it in 8 bits,
// S = min(255, sum of L'), with 255 read as "unknown" (no winner): on the rendered
// pairs of bench_sgm this gives the same disparities as the 16-bit sum.
//
// Defaults: 5 paths (OpenCV SGBM's set, one sweep) and lr_max_diff = 2 px. On the real
// Middlebury pair of benchmarks/sgm_real_pair.py 5 paths keep a lower bad-2 and a higher
// density than every OpenCV StereoSGBM mode (8 paths are a little more accurate still)
// at about 0.6x the time of 8; on the rendered VGA pairs of bench_sgm 8, 5 and 3 paths
// all do. reference_sgm in tests/c/test_sgm.cpp spells out every step; the
// matcher reproduces it bit for bit.
//
// Threads and memory: the image is cut into a fixed number of horizontal stripes
// (about 120 rows each; the count depends only on the height); each sweep starts
// kSgmWarmupRows rows outside the stripe so the vertical paths have warmed up at the
// stripe seams. The split never depends on `threads`, so the output is bit-identical
// for any thread count. Peak working memory (see sgm_working_bytes):
//   active stripes x W x stripe rows x Dp x 2 bytes   (S_down; none with 3 or 5 paths)
//   + per active stripe: path rows (1, 3 or 7 non-horizontal paths) x (2 or 3) x
//     (W + 4) x (Dp + 64) bytes, cost and S rows: W x Dp x 3 bytes (one sweep: x 4,
//     two rows of each in 8 bits), the cost's nibble planes: 2 x census bytes x (W + Dp)
//   + 2 x ceil((cw·ch - 1) / 8) bytes per pixel (census planes) + post-processing images,
// with Dp = num_disparities rounded up to 64 and active stripes = min(threads, stripes):
// ≈ 2 bytes per pixel per disparity of the stripes in flight (8 paths) and a few MB
// otherwise; 640x480x128 with 8 paths needs ~52 MB on 2 threads, ~31 MB on 1; with 3 or
// 5 paths ~12-13 MB.
//
// Instruction set: the kernels exist three times: portable C++ (compiled for the
// library baseline), AVX2 and AVX-512 (F + BW + BITALG + VBMI). Each stage kernel
// (census, cost, aggregation with its WTA and the adaptive P2, finish, median) is
// written once (sgm_<stage>_kernel.hpp) against a small vector-traits type
// (sgm_lanes_<isa>.hpp) and compiled once per instruction set (sgm_isa_<isa>.cpp,
// inside a `#pragma GCC target` region), which fills a table of the kernels
// (SgmKernels, sgm_kernels.hpp). SgmMatcher picks its table once, when it is built:
// AVX-512 when __builtin_cpu_supports reports avx512f, avx512bw, avx512bitalg and
// avx512vbmi, else AVX2 when it reports avx2, else the portable code, so the library
// needs no -mavx2/-mavx512 flag and still runs on CPUs without them. All three give
// identical bytes (tested).
//
// Where each stage lives: the census and the Birchfield–Tomasi inputs of both images
// in sgm_census.cpp, a stripe's cost / aggregation / finish rows in sgm_stripe.cpp,
// the median in sgm_median.cpp, the segment filter in sgm_segments.cpp, the
// matcher's stage sequence, its checks and its memory model in sgm.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

namespace sgg::detail {

constexpr int32_t kSgmMaxCost = 63;       // clamp of the per-pixel matching cost
constexpr int32_t kSgmMaxP2 = 255 - kSgmMaxCost;
constexpr int32_t kSgmWarmupRows = 4;     // rows each sweep starts outside the stripe
constexpr int32_t kSgmStripeRows = 120;   // nominal output rows per stripe
constexpr int32_t kSgmWarmupCols = 8;     // columns the sweeps start left of the first valid one
constexpr int32_t kMedianFillCount = 5;   // valid pixels of a 3x3 window that fill its invalid centre

struct SgmParams {
    int32_t min_disparity = 0;         // [0, 512]
    int32_t num_disparities = 128;     // multiple of 16 in [16, 256]
    int32_t census_width = 9;          // odd, 5..9
    int32_t census_height = 7;         // odd, 5..7
    float bt_weight = 0.0f;            // [0, 4]; 0 = census only
    int32_t paths = 5;                 // 3, 4, 5, 8 or 16 (3 and 5: one sweep); see Defaults above
    int32_t p1 = 11;                   // [1, 192], in cost units (see the scale above)
    int32_t p2 = 110;                  // [p1, 192]
    bool p2_adaptive = true;           // P2·32/(32 + |ΔI|) along the path, never below P1
    float uniqueness_ratio = 0.05f;    // [0, 0.5]: best <= (1 - ratio) · second best (|Δd| > 1)
    bool lr_check = true;
    int32_t lr_max_diff = 2;           // [0, 16] pixels (see Defaults above)
    int32_t segment_min_size = 200;    // [0, 1e6] pixels (rc_visard "seg"); 0 = off
    float segment_max_diff = 1.0f;     // [0, 16] disparity step that still connects neighbours
    bool median3 = true;               // 3x3 median over the valid pixels (see median3_rows)
    bool subpixel = true;              // equiangular fit through S(d-1), S(d), S(d+1)
    bool match_left_strip = false;     // see header of SgmMatcher::match
    int32_t threads = 1;               // [1, 256]
};

// The inclusive range of each interval field, written once: the stage's validator and the
// config table (config.cpp: sgg_config_validate, sgg_config_field_*) both expand this list.
// Rules between fields or on steps stay in the validator.
#define SGG_SGM_BOUNDS(X)                                                                  \
    X(min_disparity, 0, 512) X(num_disparities, 16, 256) X(census_width, 5, 9)            \
    X(census_height, 5, 7) X(bt_weight, 0.0, 4.0) X(paths, 3, 16) X(p1, 1, kSgmMaxP2)     \
    X(p2, 1, kSgmMaxP2) X(uniqueness_ratio, 0.0, 0.5) X(lr_max_diff, 0, 16)               \
    X(segment_min_size, 0, 1000000) X(segment_max_diff, 0.0, 16.0)

// Throws Error(kInvalidArgument, "sgm.<field> = <v> ...range...") for a bad value: the
// SGG_SGM_BOUNDS ranges, then p2 >= p1, multiples of 16, odd census sizes, the path counts.
void validate_sgm_params(const SgmParams& p, int32_t width, int32_t height);

// Peak working memory in bytes of SgmMatcher::match for this image size.
size_t sgm_working_bytes(const SgmParams& p, int32_t width, int32_t height);

enum class SgmIsa { kPortable, kAvx2, kAvx512 };

// Census transform of rows [y_begin, y_end) into byte-planes: bit b of plane k is
// neighbour 8k + b of the cw x ch window in raster order (centre skipped), set when
// that neighbour is darker than the centre; borders replicate the edge pixels.
// Plane k, row y starts at planes + k·plane_size + y·plane_row_length; with `reverse`
// pixel x is stored at column width - 1 - x (the layout of the right image, which
// makes the disparities of one left pixel consecutive in memory).
void census_byte_planes(const uint8_t* image, size_t stride, int width, int height, int cw,
                        int ch, int y_begin, int y_end, bool reverse, size_t plane_row_length,
                        uint8_t* planes, size_t plane_size, SgmIsa isa = SgmIsa::kPortable);

// Storage for the SIMD rows, 64-byte aligned so that whole-vector loads and stores of
// aligned offsets never split a cache line.
template <typename T>
struct CacheLineAllocator {
    using value_type = T;
    CacheLineAllocator() = default;
    template <typename U>
    CacheLineAllocator(const CacheLineAllocator<U>&) {}
    T* allocate(size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(64))); }
    void deallocate(T* p, size_t) { ::operator delete(p, std::align_val_t(64)); }
    template <typename U>
    bool operator==(const CacheLineAllocator<U>&) const { return true; }
    template <typename U>
    bool operator!=(const CacheLineAllocator<U>&) const { return false; }
};
template <typename T>
using AlignedVector = std::vector<T, CacheLineAllocator<T>>;

// The matcher's 3x3 median (see SgmParams::median3) on a width x height float image,
// 0 = invalid; for the tests.
std::vector<float> median3_filter(const std::vector<float>& image, int width, int height,
                                  SgmIsa isa = SgmIsa::kPortable);

// The matcher's small-segment filter (see SgmParams::segment_min_size) on a width x
// height image, 0 = invalid, in place; for the tests.
void remove_small_segments(std::vector<float>& disparity, int width, int height, int min_size,
                           float max_diff, int threads);

// The segment filter as the matcher runs it (sgm_segments.cpp): on the disparity image
// in place (stride in elements), clearing the confidence of each removed pixel too
// (optional: nullptr), with working arrays reused across calls.
struct SegmentBuffers {
    std::vector<int32_t> labels, parent, used, count;
};
void remove_small_segments(float* disparity, size_t stride, float* confidence,
                           size_t confidence_stride, int width, int height, int min_size,
                           float max_diff, int threads, SegmentBuffers& buffers);

bool sgm_avx2_supported();
bool sgm_avx512_supported();  // AVX-512F + BW + BITALG + VBMI

// The best SGM kernel table on this CPU.
SgmIsa native_sgm_isa();
// The table a matcher takes when it is created: the best one of the level SGMGRASP_ISA
// chooses (core/isa.hpp: isa_choice), unless SGMGRASP_SGM_ISA (portable, avx2, avx512 or
// native) names one (read on each call). Throws Error(kInvalidArgument) for an unknown name
// of either variable and Error(kUnsupported) for a level or table this CPU lacks.
SgmIsa sgm_isa_choice();

struct SgmKernels;  // sgm_kernels.hpp

// The per-call state of SgmMatcher::match that its stripe tasks share, read-only: the
// census byte-planes of both images and the Birchfield–Tomasi inputs (sgm_census.cpp).
struct SgmFrame {
    int32_t width = 0, height = 0, padded_d = 0, census_bytes = 0;
    std::vector<uint8_t> left_planes;       // census byte-planes [byte][y][x]
    std::vector<uint8_t> right_planes;      // [byte][y][reversed x + padding]
    const uint8_t* left_image = nullptr;    // the caller's left image (grey for P2 and BT)
    size_t left_image_stride = 0;
    std::vector<uint8_t> right_grey_rev;    // BT only: the right image reversed like the planes,
    std::vector<uint8_t> left_bt_min, left_bt_max, right_bt_min_rev, right_bt_max_rev;  // extrema
};

// The buffers of one stripe task, reused across calls.
struct StripeBuffers {
    AlignedVector<uint16_t> sum;       // top-down S of the stripe's output rows
    AlignedVector<uint8_t> cost_row;   // C of one row
    std::vector<uint8_t> cost_nibbles; // the cost kernel's scratch (CostRowArgs::nibbles)
    AlignedVector<uint16_t> sum_row;   // complete S of one row
    AlignedVector<uint8_t> sum_row8;   // single sweep: 8-bit S of two rows
    AlignedVector<uint8_t> path_rows;  // L' ring rows per path, guards, a zero row
    std::vector<size_t> path_rows_geometry;  // what path_rows was set up for
    std::vector<uint8_t> p2;           // P2 of one row, per path
    std::vector<uint8_t> trail_p2;     // P2 of the fused right-to-left path (5 paths)
    std::vector<uint8_t> pad_mask;     // 0xFF on lanes >= num_disparities
    std::vector<uint16_t> right_min;   // right-image WTA, reversed x
    std::vector<uint16_t> right_arg;
    std::vector<uint8_t> right_min8;   // the same for the 8-bit S
    std::vector<uint8_t> right_arg8;
    std::vector<uint8_t> exclude;      // 8-bit WTA lane masks (see WtaRow)
    std::vector<uint8_t> window;
    std::vector<uint16_t> exclude16;   // the same for the 16-bit WTA
    std::vector<uint16_t> window16;
    std::vector<uint16_t> unique_bound;  // per best S: smallest passing second best
    std::vector<int16_t> best;         // left WTA of one row
    std::vector<uint16_t> best_cost;
    std::vector<uint16_t> second_cost;
    std::vector<uint16_t> below_cost;  // S at best - 1 and best + 1 (sub-pixel fit)
    std::vector<uint16_t> above_cost;
    std::vector<int16_t> right_best;   // right WTA index at each left winner's match
};

class SgmMatcher {
public:
    explicit SgmMatcher(const SgmParams& p);

    // left/right: rectified 8-bit grey images, row-major, strides in bytes.
    // disparity: float32 (left image reference, x_right = x_left - d), 0 = invalid;
    // stride in elements. confidence: optional (nullptr allowed), float32 in [0, 1]
    // = 1 - S_best / S_second (0 where invalid), stride in elements.
    // Columns x < min_disparity + num_disparities - 1 cannot be seen over the full
    // range by the right camera: they stay invalid unless match_left_strip, which
    // matches them over the reduced range d <= x.
    void match(const uint8_t* left, size_t left_stride, const uint8_t* right,
               size_t right_stride, int32_t width, int32_t height, float* disparity,
               size_t disparity_stride, float* confidence, size_t confidence_stride);

    const SgmParams& params() const { return params_; }

    // Kernel selection (default: the widest the CPU has, see the header comment).
    // Requesting kAvx2 / kAvx512 on a CPU without it throws Error(kUnsupported). Used by
    // the tests to compare the instruction sets.
    void set_isa(SgmIsa isa);
    SgmIsa isa() const { return isa_; }

private:
    // The stages of match, in order.
    void compute_census(const uint8_t* left, size_t left_stride, const uint8_t* right,
                        size_t right_stride);                                  // sgm_census.cpp
    void match_stripes(float* disparity, size_t disparity_stride, float* confidence,
                       size_t confidence_stride);                              // sgm.cpp
    void run_stripe(int stripe, int num_stripes, StripeBuffers& buf, float* disparity,
                    size_t disparity_stride, float* confidence, size_t confidence_stride);  // sgm_stripe.cpp
    void median_filter(float* disparity, size_t disparity_stride, float* confidence,
                       size_t confidence_stride);                              // sgm_median.cpp
    // The median's padded input, whose rows the stripe tasks copy in (sgm_median.cpp).
    void prepare_median_input();
    void copy_median_input_rows(int y_begin, int y_end, const float* disparity,
                                size_t disparity_stride);

    SgmParams params_;
    SgmIsa isa_;
    const SgmKernels* kernels_;              // of isa_
    SgmFrame frame_;
    std::vector<StripeBuffers> stripe_buffers_;
    std::vector<float> scratch_;             // median input image
    SegmentBuffers segment_buffers_;
};

}  // namespace sgg::detail
