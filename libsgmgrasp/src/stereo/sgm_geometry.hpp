// How the SGM cuts an image into work and lays out its rows: stripes, bands, padded
// disparity lanes, path directions and the path-row slots. Shared by the stages
// (sgm_stripe.cpp, sgm_segments.cpp) and the memory model (sgm.cpp).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "stereo/sgm.hpp"

namespace sgg::detail {

// Path rows: each pixel's Dp lanes fill the start of a 64-byte aligned slot of Dp + 64
// bytes whose last 64 bytes are 0xFF (and a 0xFF lead of kPathRowLead bytes precedes
// the first slot), so that the d-1 / d+1 neighbours of the first / last lane read 255
// (and P1 + 255 saturates, never winning the min) while the loads and stores of the
// lanes themselves never split a cache line. Two guard pixels with zero lanes (a
// predecessor outside the image: L' = 0) sit at each end of a row.
constexpr size_t kPathRowLead = 64;
constexpr int kGuardPixels = 2;

struct Direction {
    int dx, dy;  // the predecessor of (x, y) along the path is (x - dx, y - dy)
};

// The non-horizontal paths of the top-down sweep (predecessor above); the bottom-up
// sweep uses the same with dy negated, and each sweep adds one horizontal path
// (left to right top-down, right to left bottom-up). 16 paths add the "knight"
// directions that Hirschmüller steps as one axis plus one diagonal step.
inline std::vector<Direction> downward_directions(int paths) {
    std::vector<Direction> dirs = {{0, 1}};
    if (paths >= 5) dirs.insert(dirs.end(), {{1, 1}, {-1, 1}});
    if (paths >= 16) dirs.insert(dirs.end(), {{2, 1}, {-2, 1}, {1, 2}, {-1, 2}});
    return dirs;
}

// 3 and 5 paths (OpenCV SGBM_3WAY's and SGBM's sets) run as one top-down sweep with
// an 8-bit S; 4, 8 and 16 as two sweeps over a stored 16-bit S.
inline bool single_sweep(int paths) { return paths == 3 || paths == 5; }

inline int round_up(int v, int m) { return (v + m - 1) / m * m; }

// First row of band `band` of `bands` equal bands of `height` rows (the stripes, and
// the bands of the segment labelling).
inline int band_begin(int band, int bands, int height) { return int(int64_t(band) * height / bands); }

inline int stripe_count(int height) {
    return std::max(1, (height + kSgmStripeRows / 2) / kSgmStripeRows);
}

// Bytes of the census descriptor of a cw x ch window (centre skipped).
inline int census_byte_count(int cw, int ch) { return (cw * ch - 1 + 7) / 8; }

// Length of a reversed right-image row: the image, the lanes a left pixel's range
// reaches past its left edge (zero census, maximum cost) and a vector of slack.
inline size_t right_row_length(int width, int min_disparity, int padded_d) {
    return size_t(width) + size_t(min_disparity) + size_t(padded_d) + 32;
}

// The cost kernel's nibble planes (CostRowArgs::nibbles): the low and the high nibbles of
// each census byte's reversed right row, over the indices a row's columns read.
inline size_t cost_row_nibble_stride(int width, int padded_d) { return size_t(width) + size_t(padded_d); }
inline size_t cost_row_nibble_bytes(int census_bytes, int width, int padded_d) {
    return 2 * size_t(census_bytes) * cost_row_nibble_stride(width, padded_d);
}

}  // namespace sgg::detail
