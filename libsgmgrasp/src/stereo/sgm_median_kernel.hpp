// SGM stage: the 3x3 median over the valid pixels. Plain C++ with GCC vector
// extensions, so that each instruction set gets its own vectorised copy.
// NOT an ordinary header: sgm_isa_portable.cpp, sgm_isa_avx2.cpp and sgm_isa_avx512.cpp
// each include it once, inside their instruction set's namespace (which defines the
// vector traits `V`, see sgm_lanes_portable.hpp) and, for the SIMD ones, inside its
// `#pragma GCC target(...)` region, so every function here is compiled for that
// instruction set. Hence no include guard and no includes: the including file has them.

// 3x3 median over the valid (non-zero) pixels of the window, for each valid pixel and
// for each invalid one whose window holds at least kMedianFillCount valid pixels (a
// pinhole inside a matched surface closes, as under the median that OpenCV SGBM and
// libSGM run over the raw disparity, while edges of wider holes stay); rows
// [y_begin, y_end) of dst from src, a (width + 2) x (height + 2) copy of the image
// with a border of invalid pixels (and 16 floats of slack after it). Upper median
// for an even count: always one of the inputs, so integer disparities stay integers.
// Pixels go in blocks of kBlock lanes: invalid neighbours become +FLT_MAX (sorted
// last), a sorting network puts the 5 lowest of the 9 values of every lane in order at
// once (vectorisable min/max), and lane i takes sorted[valid_count / 2] (<= 4).
// The 25-comparator sorting network for 9 inputs (Floyd; Knuth, TAOCP 5.3.4) less the
// 3 comparators that only order the 4 highest: (i, j) puts the lower value in i.
constexpr std::pair<int, int> kMedianNetwork[] = {
    {0, 3}, {1, 7}, {2, 5}, {4, 8}, {0, 7}, {2, 4}, {3, 8}, {5, 6}, {0, 2}, {1, 3}, {4, 5},
    {7, 8}, {1, 4}, {3, 6}, {5, 7}, {0, 1}, {2, 4}, {3, 5}, {2, 3}, {4, 5}, {1, 2}, {3, 4}};

void median3_rows(const float* src, int width, int height, int y_begin, int y_end, float* dst,
                  size_t dst_stride) {
    // GCC vector extensions, one native register per block (16 floats in a zmm, 8 in a
    // ymm, 4 in an xmm): a wider generic vector than the target's registers is lowered to
    // scalar code here, not split.
    constexpr int kBlock = V::kLanes / 4;
    using Floats = float __attribute__((vector_size(4 * kBlock)));
    using Ints = int32_t __attribute__((vector_size(4 * kBlock)));
    Floats invalid;
    for (int i = 0; i < kBlock; ++i) invalid[i] = std::numeric_limits<float>::max();
    const Floats zero = invalid - invalid;
    const size_t padded_w = size_t(width) + 2;
    for (int y = y_begin; y < y_end; ++y) {
        for (int x0 = 0; x0 < width; x0 += kBlock) {
            Floats v[9];
            Ints valid = {};
            for (int k = 0; k < 9; ++k) {
                Floats row;
                std::memcpy(&row, src + size_t(y + k / 3) * padded_w + size_t(x0 + k % 3), sizeof row);
                const Ints present = row != zero;  // -1 where valid
                v[k] = present ? row : invalid;
                valid -= present;
            }
            // Fully unrolled so that v stays in registers.
#pragma GCC unroll 22
            for (const auto& [i, j] : kMedianNetwork) {
                const Floats lo = v[j] < v[i] ? v[j] : v[i];
                v[j] = v[j] < v[i] ? v[i] : v[j];
                v[i] = lo;
            }
            const Ints rank = valid / 2;  // 0..4
            Floats median = v[0];
            for (int r = 1; r <= 4; ++r) median = rank == r ? v[r] : median;
            float* out = dst + size_t(y) * dst_stride + x0;
            const float* centre = src + size_t(y + 1) * padded_w + size_t(x0 + 1);
            Floats centre_row, kept;
            std::memcpy(&centre_row, centre, sizeof centre_row);
            const Ints take = (centre_row != zero) | (valid >= kMedianFillCount);
            if (width - x0 >= kBlock) {
                std::memcpy(&kept, out, sizeof kept);
                kept = take ? median : kept;
                std::memcpy(out, &kept, sizeof kept);
                continue;
            }
            for (int i = 0; i < width - x0; ++i)
                if (take[i]) out[i] = median[i];
        }
    }
}
