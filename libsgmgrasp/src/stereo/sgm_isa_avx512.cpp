// The SGM kernels compiled for AVX-512 (F + BW + BITALG + VBMI): the vector traits of
// sgm_lanes_avx512.hpp and the stage kernels (sgm_*_kernel.hpp) inside a
// `#pragma GCC target(...)` region, and their table. Every header the kernels need comes
// first, outside the region, so that only the kernels themselves are compiled for this
// instruction set.
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "stereo/sgm.hpp"
#include "stereo/sgm_kernels.hpp"

#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw,avx512bitalg,avx512vbmi")
// GCC 12's AVX-512 cast/extract intrinsics start from _mm*_undefined_*() and trip a
// false -Wmaybe-uninitialized (and -Wuninitialized once inlined into the WTA).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include "stereo/sgm_lanes_avx512.hpp"

namespace sgg::detail::avx512 {
namespace {
#include "stereo/sgm_census_kernel.hpp"
#include "stereo/sgm_cost_kernel.hpp"
#include "stereo/sgm_aggregate_kernel.hpp"
#include "stereo/sgm_finish_kernel.hpp"
#include "stereo/sgm_median_kernel.hpp"
}  // namespace
}  // namespace sgg::detail::avx512
#pragma GCC diagnostic pop
#pragma GCC pop_options

namespace sgg::detail {

const SgmKernels& sgm_kernels_avx512() {
    static constexpr SgmKernels kernels = {
        avx512::census_planes, avx512::cost_row,     avx512::adaptive_p2_row,
        avx512::aggregate_row_for, avx512::finish_row, avx512::median3_rows};
    return kernels;
}

}  // namespace sgg::detail
