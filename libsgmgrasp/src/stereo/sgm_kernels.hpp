// What the SGM kernels take and the table of them per instruction set. The kernels
// are written once (sgm_*_kernel.hpp) against a vector-traits type and compiled once
// per instruction set (sgm_isa_portable.cpp, sgm_isa_avx2.cpp, sgm_isa_avx512.cpp);
// SgmMatcher looks up the table of its instruction set once, when it is built.
#pragma once

#include <cstddef>
#include <cstdint>

#include "stereo/sgm.hpp"
#include "stereo/sgm_geometry.hpp"

namespace sgg::detail {

constexpr uint16_t kNoRightMatch = 0x7FFF;  // above any sum (16 x 255), signed-safe
constexpr uint16_t kNoSecond = 0xFFFF;

// One row of matching costs C(x, d) = min(63, Hamming + BT term) over the columns
// [x_begin, width), Dp lanes per pixel (sgm_cost_kernel.hpp).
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
    // Scratch of cost_row_nibble_bytes(census_bytes, width, padded_d) bytes (sgm_geometry.hpp):
    // the kernels that look the popcount up by nibbles (V::kNibbleTables) split the right
    // planes there first; the others leave it alone.
    uint8_t* nibbles;
};

// kNibbleXorPopcount.row[a][b] = popcount(a ^ b) for nibbles a, b: the Hamming distance of
// two census bytes is row[l & 15][r & 15] + row[l >> 4][r >> 4], two 16-entry lookups.
struct NibbleXorPopcount {
    alignas(16) uint8_t row[16][16];
};
constexpr NibbleXorPopcount make_nibble_xor_popcount() {
    NibbleXorPopcount table{};
    for (int a = 0; a < 16; ++a)
        for (int b = 0; b < 16; ++b) {
            const int v = a ^ b;
            table.row[a][b] = uint8_t((v & 1) + ((v >> 1) & 1) + ((v >> 2) & 1) + ((v >> 3) & 1));
        }
    return table;
}
inline constexpr NibbleXorPopcount kNibbleXorPopcount = make_nibble_xor_popcount();

// What a row adds to S: nothing (warm-up rows), S = sum (kStore; kStream with
// non-temporal stores to 64-byte aligned memory, for the S volume that the bottom-up
// sweep reads back long after it has left the cache, so fetching its lines before
// writing them would be wasted), or S = sum_in + sum (kAdd).
enum class SumMode { kNone, kStore, kStream, kAdd };

// Winner-takes-all and right-image WTA of a row of S (8-bit: the single sweeps; 16-bit:
// the two sweeps), run by the aggregation on each pixel whose S it completes (see
// wta_pixel in sgm_aggregate_kernel.hpp).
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

// The kernels of one instruction set; every instruction set computes the same bits.
struct SgmKernels {
    // Census byte-planes of rows [y_begin, y_end) (see census_byte_planes in sgm.hpp).
    void (*census)(const uint8_t* image, size_t stride, int width, int height, int cw, int ch,
                   int y_begin, int y_end, bool reverse, size_t plane_row_length,
                   uint8_t* planes, size_t plane_size);
    void (*cost_row)(const CostRowArgs&);
    // Adaptive P2 of n pixels against their predecessors along a path.
    void (*adaptive_p2_row)(const uint8_t* grey, const uint8_t* pred, int n, int p1, int p2,
                            uint8_t* out);
    // The aggregation kernel (with its fused WTA) of a sweep: padded disparities (a
    // multiple of 64), whether any lane pads, 8-bit S, non-horizontal paths, trailing path.
    AggregateRowFn (*aggregate_row)(int padded_d, bool padded, bool bytes_sum, int dirs,
                                    bool trailing);
    void (*finish_row)(const FinishRow&);
    // 3x3 median of rows [y_begin, y_end) (see sgm_median_kernel.hpp).
    void (*median3_rows)(const float* src, int width, int height, int y_begin, int y_end,
                         float* dst, size_t dst_stride);
};

const SgmKernels& sgm_kernels_portable();
const SgmKernels& sgm_kernels_avx2();
const SgmKernels& sgm_kernels_avx512();
// The table of `isa` (which the caller has checked the CPU supports).
const SgmKernels& sgm_kernels(SgmIsa isa);

}  // namespace sgg::detail
