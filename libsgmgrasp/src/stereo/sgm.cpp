// Semi-Global Matching: the matcher's stage sequence, its checks, its memory model and
// the choice of the kernel table; see sgm.hpp for the pipeline and where each stage lives.
#include "stereo/sgm.hpp"

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "sgmgrasp.h"
#include "core/isa.hpp"
#include "core/parallel.hpp"
#include "stereo/sgm_geometry.hpp"
#include "stereo/sgm_kernels.hpp"

namespace sgg::detail {
namespace {

void require_not_null(const void* p, const char* what) {
    if (!p) throw Error(kNullPointer, std::string("sgm: ") + what + " is NULL");
}

void require_stride(const char* what, size_t stride, int32_t width) {
    if (stride < size_t(width))
        throw Error(kInvalidArgument, std::string("sgm: ") + what + " = " +
                                          std::to_string(stride) + " is less than width " +
                                          std::to_string(width));
}

}  // namespace

bool sgm_avx2_supported() { return __builtin_cpu_supports("avx2"); }
bool sgm_avx512_supported() {
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512bitalg") && __builtin_cpu_supports("avx512vbmi");
}

SgmIsa native_sgm_isa() {
    return sgm_avx512_supported() ? SgmIsa::kAvx512 : sgm_avx2_supported() ? SgmIsa::kAvx2 : SgmIsa::kPortable;
}

namespace {

// The SGM table a CPU of this level runs natively: the best table it supports.
SgmIsa sgm_isa_for(CpuIsa isa) {
    const SgmIsa native = native_sgm_isa();
    if (isa == native_cpu_isa()) return native;  // this CPU's own level (avx512 is always that)
    if (isa == CpuIsa::kAvx2) return native == SgmIsa::kPortable ? SgmIsa::kPortable : SgmIsa::kAvx2;
    return SgmIsa::kPortable;
}

}  // namespace

SgmIsa sgm_isa_choice() {
    SgmIsa choice = sgm_isa_for(isa_choice().embree);
    const char* variable = std::getenv("SGMGRASP_SGM_ISA");
    const std::string sgm = variable ? variable : "";
    if (!sgm.empty() && sgm != "native") {
        if (sgm == "portable") choice = SgmIsa::kPortable;
        else if (sgm == "avx2") choice = SgmIsa::kAvx2;
        else if (sgm == "avx512") choice = SgmIsa::kAvx512;
        else
            throw Error(kInvalidArgument, "SGMGRASP_SGM_ISA = '" + sgm +
                                              "' is not one of portable, avx2, avx512, native");
        if ((choice == SgmIsa::kAvx2 && !sgm_avx2_supported()) ||
            (choice == SgmIsa::kAvx512 && !sgm_avx512_supported()))
            throw Error(kUnsupported, "SGMGRASP_SGM_ISA = '" + sgm +
                                          "': this CPU lacks it (avx2 needs AVX2; avx512 needs AVX-512 F, BW, "
                                          "BITALG and VBMI)");
    }
    return choice;
}

const SgmKernels& sgm_kernels(SgmIsa isa) {
    switch (isa) {
        case SgmIsa::kAvx512: return sgm_kernels_avx512();
        case SgmIsa::kAvx2: return sgm_kernels_avx2();
        default: return sgm_kernels_portable();
    }
}

void validate_sgm_params(const SgmParams& p, int32_t width, int32_t height) {
    check_range("sgm.width", width, 1, SGG_MAX_IMAGE_SIDE);
    check_range("sgm.height", height, 1, SGG_MAX_IMAGE_SIDE);
#define SGG_CHECK(field, lo, hi) SGG_CHECK_BOUND(p, "sgm.", field, lo, hi)
    SGG_SGM_BOUNDS(SGG_CHECK)
#undef SGG_CHECK
    if (p.num_disparities % 16 != 0)
        throw Error(kInvalidArgument, "sgm.num_disparities = " + std::to_string(p.num_disparities) +
                                          " must be a multiple of 16 in [16, 256]");
    if (p.census_width % 2 == 0)
        throw Error(kInvalidArgument, "sgm.census_width = " + std::to_string(p.census_width) +
                                          " must be odd (5, 7 or 9)");
    if (p.census_height % 2 == 0)
        throw Error(kInvalidArgument, "sgm.census_height = " + std::to_string(p.census_height) +
                                          " must be odd (5 or 7)");
    if (p.paths != 3 && p.paths != 4 && p.paths != 5 && p.paths != 8 && p.paths != 16)
        throw Error(kInvalidArgument,
                    "sgm.paths = " + std::to_string(p.paths) + " must be 3, 4, 5, 8 or 16");
    check_range("sgm.p2", p.p2, p.p1, kSgmMaxP2);  // P2 >= P1
    check_range("threads", p.threads, 1, SGG_MAX_THREADS);
}

size_t sgm_working_bytes(const SgmParams& p, int32_t width, int32_t height) {
    const size_t w = size_t(width);
    const size_t dp = size_t(round_up(p.num_disparities, 64));
    const int stripes = stripe_count(height);
    const size_t out_rows = size_t((height + stripes - 1) / stripes);
    const size_t active = size_t(std::min(p.threads, stripes));
    const size_t census_bytes = size_t(census_byte_count(p.census_width, p.census_height));
    const size_t right_w = right_row_length(width, p.min_disparity, int(dp));
    const size_t dirs = p.paths <= 4 ? 1 : p.paths == 16 ? 7 : 3;
    const size_t slots = p.paths == 16 ? 3 : 2;
    const bool one_sweep = single_sweep(p.paths);
    const size_t volume_rows = one_sweep ? 0 : out_rows;  // one sweep: no S volume
    const size_t per_stripe = volume_rows * w * dp * 2 + 64 +                      // S
                              (dirs * slots + 1) * (w + 2 * kGuardPixels) * (dp + 64) + 64 +  // L' rows
                              w * dp * (one_sweep ? 4 : 3) +                      // C, S rows
                              cost_row_nibble_bytes(int(census_bytes), width, int(dp)) +  // C scratch
                              (dirs + 2) * w + dp +                               // P2, mask
                              right_w * 6 + w * 10 + 4 * dp + 3;                  // WTA rows
    const size_t shared = census_bytes * size_t(height) * (w + right_w) +  // census planes
                          (p.bt_weight > 0.0f ? size_t(height) * (2 * w + 3 * right_w) : 0) +  // BT
                          w * size_t(height) * (sizeof(float) + 3 * sizeof(int32_t));  // post
    return active * per_stripe + shared;
}

SgmMatcher::SgmMatcher(const SgmParams& p) : params_(p) {
    validate_sgm_params(p, 1, 1);
    isa_ = sgm_isa_choice();  // the best table, unless SGMGRASP_ISA / SGMGRASP_SGM_ISA say otherwise
    kernels_ = &sgm_kernels(isa_);
}

void SgmMatcher::set_isa(SgmIsa isa) {
    if (isa == SgmIsa::kAvx2 && !sgm_avx2_supported())
        throw Error(kUnsupported, "sgm: the AVX2 kernels were requested but this CPU lacks AVX2");
    if (isa == SgmIsa::kAvx512 && !sgm_avx512_supported())
        throw Error(kUnsupported,
                    "sgm: the AVX-512 kernels were requested but this CPU lacks AVX-512BW/BITALG/VBMI");
    isa_ = isa;
    kernels_ = &sgm_kernels(isa_);
}

void SgmMatcher::match(const uint8_t* left, size_t left_stride, const uint8_t* right,
                       size_t right_stride, int32_t width, int32_t height, float* disparity,
                       size_t disparity_stride, float* confidence, size_t confidence_stride) {
    validate_sgm_params(params_, width, height);
    require_not_null(left, "left image");
    require_not_null(right, "right image");
    require_not_null(disparity, "disparity output");
    require_stride("left_stride", left_stride, width);
    require_stride("right_stride", right_stride, width);
    require_stride("disparity_stride", disparity_stride, width);
    if (confidence) require_stride("confidence_stride", confidence_stride, width);

    const SgmParams& p = params_;
    frame_.width = width;
    frame_.height = height;
    frame_.padded_d = round_up(p.num_disparities, 64);
    frame_.census_bytes = census_byte_count(p.census_width, p.census_height);

    compute_census(left, left_stride, right, right_stride);
    if (p.median3) prepare_median_input();
    match_stripes(disparity, disparity_stride, confidence, confidence_stride);
    // Post-processing on the whole image (needs neighbours across stripe seams).
    if (p.median3) median_filter(disparity, disparity_stride, confidence, confidence_stride);
    if (p.segment_min_size > 0)
        remove_small_segments(disparity, disparity_stride, confidence, confidence_stride, width,
                              height, p.segment_min_size, p.segment_max_diff, p.threads,
                              segment_buffers_);
}

// The stripes in parallel, each on one of min(threads, stripes) sets of buffers; each
// task hands its rows on to the median's input while they are in cache.
void SgmMatcher::match_stripes(float* disparity, size_t disparity_stride, float* confidence,
                               size_t confidence_stride) {
    const int height = frame_.height;
    const int stripes = stripe_count(height);
    const int active = std::min(params_.threads, stripes);
    if (int(stripe_buffers_.size()) < active) stripe_buffers_.resize(active);
    std::vector<int> free_buffers;
    for (int i = 0; i < active; ++i) free_buffers.push_back(i);
    std::mutex buffers_mutex;
    parallel_for(stripes, params_.threads, [&](int stripe) {
        int slot;
        {
            std::lock_guard<std::mutex> lock(buffers_mutex);
            slot = free_buffers.back();
            free_buffers.pop_back();
        }
        try {
            run_stripe(stripe, stripes, stripe_buffers_[slot], disparity, disparity_stride,
                       confidence, confidence_stride);
        } catch (...) {
            std::lock_guard<std::mutex> lock(buffers_mutex);
            free_buffers.push_back(slot);
            throw;
        }
        {
            std::lock_guard<std::mutex> lock(buffers_mutex);
            free_buffers.push_back(slot);
        }
        if (params_.median3)
            copy_median_input_rows(band_begin(stripe, stripes, height),
                                   band_begin(stripe + 1, stripes, height), disparity, disparity_stride);
    });
}

}  // namespace sgg::detail
