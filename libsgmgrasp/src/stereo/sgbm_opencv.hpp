// OpenCV cv::StereoSGBM as a baseline / alternative sensor model, with the same
// conventions as SgmMatcher: float disparity in pixels, left reference, 0 = invalid.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sgg::detail {

struct SgbmParams {
    int32_t mode = 2;                  // 0 SGBM (5 paths), 1 HH (8 paths), 2 SGBM_3WAY, 3 HH4
    int32_t min_disparity = 0;         // [0, 512]
    int32_t num_disparities = 128;     // multiple of 16 in [16, 256]
    int32_t block_size = 5;            // odd, [1, 11]
    int32_t p1 = 8 * 5 * 5;            // OpenCV's recommended 8·blockSize², grey images
    int32_t p2 = 32 * 5 * 5;           // 32·blockSize², >= p1
    int32_t disp12_max_diff = 1;       // [-1, 16]; < 0 disables the left-right check (passed as num_disparities: OpenCV turns <= 0 into 1)
    int32_t pre_filter_cap = 63;       // [1, 63]
    int32_t uniqueness_ratio = 5;      // percent [0, 50]
    int32_t speckle_window_size = 200; // [0, 1e6] pixels; 0 = off (like SgmParams::segment_min_size)
    int32_t speckle_range = 1;         // [1, 16] pixels
    int32_t threads = 1;               // [1, 256]
};

// The inclusive range of each interval field, written once: the stage's validator and the
// config table (config.cpp: sgg_config_validate, sgg_config_field_*) both expand this list.
// Rules between fields or on steps stay in the validator.
#define SGG_SGBM_BOUNDS(X)                                                                 \
    X(mode, 0, 3) X(min_disparity, 0, 512) X(num_disparities, 16, 256) X(block_size, 1, 11) \
    X(p1, 1, 16383) X(p2, 2, 16384) X(disp12_max_diff, -1, 16) X(pre_filter_cap, 1, 63)     \
    X(uniqueness_ratio, 0, 50) X(speckle_window_size, 0, 1000000) X(speckle_range, 1, 16)

// Throws Error(kInvalidArgument, "sgbm.<field> = <v> ...") for a bad value: the
// SGG_SGBM_BOUNDS ranges, then p2 > p1 (OpenCV's rule), multiples of 16, an odd block size
// and an image wider than the disparity range.
void validate_sgbm_params(const SgbmParams& p, int32_t width, int32_t height);

// Runs cv::StereoSGBM on rectified 8-bit grey images (strides in bytes) and writes
// float disparities (stride in elements): OpenCV's 16.4 fixed point / 16, invalid -> 0,
// a valid 0 -> 1/16 px (as SgmMatcher). OpenCV always applies its 3x3 median.
// Threads: cv::setNumThreads is process-global, so this sets it to p.threads for the
// call and restores the previous value afterwards; concurrent calls from several
// threads race on that setting (the result does not change, only the speed).
void sgbm_match(const uint8_t* left, size_t left_stride, const uint8_t* right,
                size_t right_stride, int32_t width, int32_t height, const SgbmParams& p,
                float* disparity, size_t disparity_stride);

}  // namespace sgg::detail
