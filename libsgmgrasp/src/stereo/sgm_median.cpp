// SGM stage: the 3x3 median over the valid pixels, on the whole image after the
// stripes (its windows cross the stripe seams), and the confidence of the pixels it
// fills; see SgmParams::median3 and sgm_median_kernel.hpp.
#include <algorithm>
#include <cstring>
#include <vector>

#include "core/parallel.hpp"
#include "stereo/sgm.hpp"
#include "stereo/sgm_kernels.hpp"

namespace sgg::detail {
namespace {

constexpr int kRowsPerTask = 16;

}  // namespace

std::vector<float> median3_filter(const std::vector<float>& image, int width, int height,
                                  SgmIsa isa) {
    const size_t padded_w = size_t(width) + 2;
    std::vector<float> padded(padded_w * size_t(height + 2) + 16, 0.0f);
    for (int y = 0; y < height; ++y)
        std::memcpy(&padded[size_t(y + 1) * padded_w + 1], &image[size_t(y) * width],
                    size_t(width) * sizeof(float));
    std::vector<float> out = image;
    sgm_kernels(isa).median3_rows(padded.data(), width, height, 0, height, out.data(), size_t(width));
    return out;
}

// The median works on a copy with a border of invalid (0) pixels and a block of
// slack at the end; each stripe task copies its rows in while they are in cache.
void SgmMatcher::prepare_median_input() {
    const size_t w = size_t(frame_.width), h = size_t(frame_.height);
    const size_t padded_w = w + 2;
    scratch_.resize(padded_w * (h + 2) + 16);
    std::fill_n(scratch_.begin(), padded_w, 0.0f);
    std::fill(scratch_.begin() + (h + 1) * padded_w, scratch_.end(), 0.0f);
}

void SgmMatcher::copy_median_input_rows(int y_begin, int y_end, const float* disparity,
                                        size_t disparity_stride) {
    const size_t w = size_t(frame_.width), padded_w = w + 2;
    for (int y = y_begin; y < y_end; ++y) {
        float* row = &scratch_[size_t(y + 1) * padded_w];
        row[0] = row[w + 1] = 0.0f;
        std::memcpy(row + 1, disparity + size_t(y) * disparity_stride, w * sizeof(float));
    }
}

void SgmMatcher::median_filter(float* disparity, size_t disparity_stride, float* confidence,
                               size_t confidence_stride) {
    const int width = frame_.width, height = frame_.height;
    const size_t padded_w = size_t(width) + 2;
    const int row_tasks = (height + kRowsPerTask - 1) / kRowsPerTask;
    const auto median3 = kernels_->median3_rows;
    parallel_for(row_tasks, params_.threads, [&](int task) {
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

}  // namespace sgg::detail
