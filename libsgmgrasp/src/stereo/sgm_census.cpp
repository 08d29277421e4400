// SGM stage: the census byte-planes of both images and, with a BT term, the
// Birchfield–Tomasi inputs (the right image and its extrema reversed like its planes),
// in bands of rows in parallel; see sgm.hpp.
#include <algorithm>
#include <cstring>
#include <vector>

#include "core/parallel.hpp"
#include "stereo/sgm.hpp"
#include "stereo/sgm_geometry.hpp"
#include "stereo/sgm_kernels.hpp"

namespace sgg::detail {
namespace {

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

}  // namespace

void census_byte_planes(const uint8_t* image, size_t stride, int width, int height, int cw,
                        int ch, int y_begin, int y_end, bool reverse, size_t plane_row_length,
                        uint8_t* planes, size_t plane_size, SgmIsa isa) {
    sgm_kernels(isa).census(image, stride, width, height, cw, ch, y_begin, y_end, reverse,
                            plane_row_length, planes, plane_size);
}

void SgmMatcher::compute_census(const uint8_t* left, size_t left_stride, const uint8_t* right,
                                size_t right_stride) {
    const SgmParams& p = params_;
    SgmFrame& f = frame_;
    const int width = f.width, height = f.height;
    const size_t w = size_t(width), h = size_t(height);
    const size_t right_w = right_row_length(width, p.min_disparity, f.padded_d);

    // Census planes (right rows reversed and zero padded past the left image edge;
    // those lanes are overwritten with the maximum cost later). Every byte is written
    // by the census tasks below, so no clearing here.
    f.left_planes.resize(size_t(f.census_bytes) * h * w);
    f.right_planes.resize(size_t(f.census_bytes) * h * right_w);
    const bool use_bt = p.bt_weight > 0.0f;
    const size_t bt_size = use_bt ? h : 0;
    f.left_image = left;
    f.left_image_stride = left_stride;
    f.left_bt_min.assign(bt_size * w, 0);
    f.left_bt_max.assign(bt_size * w, 0);
    f.right_grey_rev.assign(bt_size * right_w, 0);
    f.right_bt_min_rev.assign(bt_size * right_w, 0);
    f.right_bt_max_rev.assign(bt_size * right_w, 0);
    const auto census = kernels_->census;
    constexpr int kRowsPerTask = 16;
    const int row_tasks = (height + kRowsPerTask - 1) / kRowsPerTask;
    parallel_for(row_tasks, p.threads, [&](int task) {
        const int y0 = task * kRowsPerTask, y1 = std::min(height, y0 + kRowsPerTask);
        census(left, left_stride, width, height, p.census_width, p.census_height, y0, y1, false, w,
               f.left_planes.data(), h * w);
        census(right, right_stride, width, height, p.census_width, p.census_height, y0, y1, true,
               right_w, f.right_planes.data(), h * right_w);
        for (int k = 0; k < f.census_bytes; ++k)
            for (int y = y0; y < y1; ++y)
                std::memset(&f.right_planes[(size_t(k) * h + size_t(y)) * right_w + w], 0, right_w - w);
        if (!use_bt) return;
        std::vector<uint8_t> lo(w), hi(w);
        for (int y = y0; y < y1; ++y) {
            const uint8_t* l = left + size_t(y) * left_stride;
            const uint8_t* r = right + size_t(y) * right_stride;
            bt_extrema(l, width, &f.left_bt_min[size_t(y) * w], &f.left_bt_max[size_t(y) * w]);
            bt_extrema(r, width, lo.data(), hi.data());
            for (size_t x = 0; x < w; ++x) {
                const size_t j = size_t(y) * right_w + (w - 1 - x);
                f.right_grey_rev[j] = r[x];
                f.right_bt_min_rev[j] = lo[x];
                f.right_bt_max_rev[j] = hi[x];
            }
        }
    });
}

}  // namespace sgg::detail
