// cv::StereoSGBM wrapper; see sgbm_opencv.hpp.
#include "stereo/sgbm_opencv.hpp"

#include <algorithm>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <string>

#include "core/error.hpp"
#include "sgmgrasp.h"

namespace sgg::detail {

void validate_sgbm_params(const SgbmParams& p, int32_t width, int32_t height) {
    check_range("sgbm.width", width, 1, SGG_MAX_IMAGE_SIDE);
    check_range("sgbm.height", height, 1, SGG_MAX_IMAGE_SIDE);
#define SGG_CHECK(field, lo, hi) SGG_CHECK_BOUND(p, "sgbm.", field, lo, hi)
    SGG_SGBM_BOUNDS(SGG_CHECK)
#undef SGG_CHECK
    if (p.num_disparities % 16 != 0)
        throw Error(kInvalidArgument, "sgbm.num_disparities = " +
                                          std::to_string(p.num_disparities) +
                                          " must be a multiple of 16 in [16, 256]");
    if (p.block_size % 2 == 0)
        throw Error(kInvalidArgument,
                    "sgbm.block_size = " + std::to_string(p.block_size) + " must be odd");
    check_range("sgbm.p2", p.p2, p.p1 + 1, 16384);  // OpenCV requires P2 > P1
    check_range("threads", p.threads, 1, SGG_MAX_THREADS);
    // OpenCV needs a column with the whole disparity range left of it; on a narrower image
    // StereoSGBM::compute reads outside its buffers or throws from a destructor (std::terminate).
    if (int64_t(width) <= int64_t(p.min_disparity) + p.num_disparities)
        throw Error(kInvalidArgument,
                    "sgbm: width = " + std::to_string(width) +
                        " must exceed sgbm.min_disparity + sgbm.num_disparities = " +
                        std::to_string(p.min_disparity + p.num_disparities));
}

void sgbm_match(const uint8_t* left, size_t left_stride, const uint8_t* right,
                size_t right_stride, int32_t width, int32_t height, const SgbmParams& p,
                float* disparity, size_t disparity_stride) {
    validate_sgbm_params(p, width, height);
    if (!left) throw Error(kNullPointer, "sgbm: left image is NULL");
    if (!right) throw Error(kNullPointer, "sgbm: right image is NULL");
    if (!disparity) throw Error(kNullPointer, "sgbm: disparity output is NULL");
    auto require_stride = [&](const char* what, size_t stride) {
        if (stride < size_t(width))
            throw Error(kInvalidArgument, std::string("sgbm: ") + what + " = " +
                                              std::to_string(stride) + " is less than width " +
                                              std::to_string(width));
    };
    require_stride("left_stride", left_stride);
    require_stride("right_stride", right_stride);
    require_stride("disparity_stride", disparity_stride);

    const cv::Mat l(height, width, CV_8UC1, const_cast<uint8_t*>(left), left_stride);
    const cv::Mat r(height, width, CV_8UC1, const_cast<uint8_t*>(right), right_stride);
    // OpenCV turns disp12MaxDiff <= 0 into 1, so it cannot switch the left-right check off;
    // -1 does it here with a tolerance no two disparities of the range can exceed.
    const int disp12_max_diff = p.disp12_max_diff < 0 ? p.num_disparities : p.disp12_max_diff;
    auto sgbm = cv::StereoSGBM::create(p.min_disparity, p.num_disparities, p.block_size, p.p1,
                                       p.p2, disp12_max_diff, p.pre_filter_cap,
                                       p.uniqueness_ratio, p.speckle_window_size,
                                       p.speckle_range, p.mode);
    cv::Mat fixed_point;  // CV_16S, disparity x 16, invalid = (min_disparity - 1) x 16
    const int previous_threads = cv::getNumThreads();
    // No more threads than the machine has: OpenCV's TBB back end would otherwise print "TBB
    // Warning: The number of workers is currently limited to ..." on stderr (threads = 163 on
    // 2 cores), and more threads than cores gain nothing. The disparities do not depend on it.
    cv::setNumThreads(std::min(p.threads, std::max(1, cv::getNumberOfCPUs())));
    try {
        sgbm->compute(l, r, fixed_point);
    } catch (const cv::Exception& e) {
        cv::setNumThreads(previous_threads);
        throw Error(kInternal, std::string("sgbm: OpenCV failed: ") + e.what());
    }
    cv::setNumThreads(previous_threads);

    const int16_t invalid = int16_t((p.min_disparity - 1) * 16);
    for (int y = 0; y < height; ++y) {
        const int16_t* in = fixed_point.ptr<int16_t>(y);
        float* out = disparity + size_t(y) * disparity_stride;
        for (int x = 0; x < width; ++x) {
            // OpenCV marks invalid pixels with values below min_disparity.
            out[x] = in[x] <= invalid || in[x] < p.min_disparity * 16
                         ? 0.0f
                         : std::max(float(in[x]) / 16.0f, 0.0625f);
        }
    }
}

}  // namespace sgg::detail
