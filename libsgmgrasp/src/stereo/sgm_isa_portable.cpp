// The SGM kernels compiled for the library's baseline instruction set (no target region:
// the baseline flags): the vector traits of sgm_lanes_portable.hpp, the stage kernels
// (sgm_*_kernel.hpp) inside this instruction set's namespace, and their table.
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
#include "stereo/sgm_lanes_portable.hpp"

namespace sgg::detail::portable {
namespace {
#include "stereo/sgm_census_kernel.hpp"
#include "stereo/sgm_cost_kernel.hpp"
#include "stereo/sgm_aggregate_kernel.hpp"
#include "stereo/sgm_finish_kernel.hpp"
#include "stereo/sgm_median_kernel.hpp"
}  // namespace
}  // namespace sgg::detail::portable

namespace sgg::detail {

const SgmKernels& sgm_kernels_portable() {
    static constexpr SgmKernels kernels = {
        portable::census_planes, portable::cost_row,     portable::adaptive_p2_row,
        portable::aggregate_row_for, portable::finish_row, portable::median3_rows};
    return kernels;
}

}  // namespace sgg::detail
