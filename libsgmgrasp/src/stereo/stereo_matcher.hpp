// The one matcher interface of the library: what a context runs on its rendered pair
// and what an sgg_matcher runs on the caller's, either our SGM (sgm.hpp) or OpenCV's
// StereoSGBM (sgbm_opencv.hpp), chosen once when it is built.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "stereo/sgbm_opencv.hpp"
#include "stereo/sgm.hpp"

namespace sgg::detail {

enum class MatcherKind { kNone, kSgm, kOpenCvSgbm };

struct MatcherParams {
    MatcherKind kind = MatcherKind::kSgm;
    SgmParams sgm;    // with kSgm
    SgbmParams sgbm;  // with kOpenCvSgbm
};

class StereoMatcher {
public:
    // kind must not be kNone.
    explicit StereoMatcher(const MatcherParams& params);

    // Only SGM computes a confidence.
    bool has_confidence() const { return sgm_ != nullptr; }

    // Rectified 8-bit grey images (strides in bytes) to float disparities, left image
    // reference, 0 = invalid (strides in elements). confidence: nullptr, or (SGM only)
    // 1 - S_best / S_second, else Error(kUnsupported).
    void match(const uint8_t* left, size_t left_stride, const uint8_t* right, size_t right_stride,
               int32_t width, int32_t height, float* disparity, size_t disparity_stride,
               float* confidence, size_t confidence_stride);

private:
    std::unique_ptr<SgmMatcher> sgm_;  // with SGM; its buffers live across calls
    SgbmParams sgbm_;
};

}  // namespace sgg::detail
