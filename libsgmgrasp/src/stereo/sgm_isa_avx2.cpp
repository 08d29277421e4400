// The SGM kernels compiled for AVX2: the vector traits of sgm_lanes_avx2.hpp and the stage
// kernels (sgm_*_kernel.hpp) inside a `#pragma GCC target("avx2")` region, and their table.
// Every header the kernels need comes first, outside the region, so that only the
// kernels themselves are compiled for this instruction set.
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
#pragma GCC target("avx2")
#include "stereo/sgm_lanes_avx2.hpp"

namespace sgg::detail::avx2 {
namespace {
#include "stereo/sgm_census_kernel.hpp"
#include "stereo/sgm_cost_kernel.hpp"
#include "stereo/sgm_aggregate_kernel.hpp"
#include "stereo/sgm_finish_kernel.hpp"
#include "stereo/sgm_median_kernel.hpp"
}  // namespace
}  // namespace sgg::detail::avx2
#pragma GCC pop_options

namespace sgg::detail {

const SgmKernels& sgm_kernels_avx2() {
    static constexpr SgmKernels kernels = {
        avx2::census_planes, avx2::cost_row,     avx2::adaptive_p2_row,
        avx2::aggregate_row_for, avx2::finish_row, avx2::median3_rows};
    return kernels;
}

}  // namespace sgg::detail
