#include "stereo/stereo_matcher.hpp"

#include "core/error.hpp"

namespace sgg::detail {

StereoMatcher::StereoMatcher(const MatcherParams& params) : sgbm_(params.sgbm) {
    if (params.kind == MatcherKind::kNone) throw Error(kInternal, "StereoMatcher built without a matcher");
    if (params.kind == MatcherKind::kSgm) sgm_ = std::make_unique<SgmMatcher>(params.sgm);
}

void StereoMatcher::match(const uint8_t* left, size_t left_stride, const uint8_t* right,
                          size_t right_stride, int32_t width, int32_t height, float* disparity,
                          size_t disparity_stride, float* confidence, size_t confidence_stride) {
    if (sgm_) {
        sgm_->match(left, left_stride, right, right_stride, width, height, disparity,
                    disparity_stride, confidence, confidence_stride);
        return;
    }
    if (confidence) throw Error(kUnsupported, "confidence is only computed by SGG_MATCHER_SGM; pass NULL");
    sgbm_match(left, left_stride, right, right_stride, width, height, sgbm_, disparity, disparity_stride);
}

}  // namespace sgg::detail
