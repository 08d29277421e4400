// SGM stage: the matching cost of one row, C(x, d) = min(63, Hamming distance of the
// census descriptors + floor(BT · round(16 · bt_weight) / 16)), written once against the
// vector traits V: kLanes disparities of one pixel at a time, the census bytes of the
// left pixel broadcast, those of the reversed right row loaded (its disparities are
// consecutive in memory).
// NOT an ordinary header: sgm_isa_portable.cpp, sgm_isa_avx2.cpp and sgm_isa_avx512.cpp
// each include it once, inside their instruction set's namespace (which defines the
// vector traits `V`, see sgm_lanes_portable.hpp) and, for the SIMD ones, inside its
// `#pragma GCC target(...)` region, so every function here is compiled for that
// instruction set. Hence no include guard and no includes: the including file has them.

// kCensusBytes > 0 fixes the census size at compile time (0: a.census_bytes).
template <int kCensusBytes>
void cost_row_for(const CostRowArgs& a) {
    using T = typename V::T;
    const int census_bytes = kCensusBytes > 0 ? kCensusBytes : a.census_bytes;
    const T max_cost = V::set1(uint8_t(kSgmMaxCost));
    const typename V::U weight = V::set1_16(uint16_t(a.bt_weight_q));
    // Locals, so the stores to the cost row cannot make the compiler reload them.
    const uint8_t* left_planes[8];
    const uint8_t* right_planes[8];
    for (int k = 0; k < census_bytes; ++k)
        left_planes[k] = a.left_planes[k], right_planes[k] = a.right_planes[k];
    const bool bt = a.bt_weight_q > 0;
    const int padded_d = a.padded_d;
    for (int x = a.x_begin; x < a.width; ++x) {
        // Right pixel x - min_d - i sits at reversed index j0 + i.
        const int j0 = a.width - 1 - x + a.min_disparity;
        uint8_t* out = a.cost + size_t(x) * size_t(padded_d);
        T left_bytes[8];
        for (int k = 0; k < census_bytes; ++k) left_bytes[k] = V::set1(left_planes[k][x]);
        for (int i = 0; i < padded_d; i += V::kLanes) {
            T c = V::set1(0);
            for (int k = 0; k < census_bytes; ++k)
                c = V::add(c, V::popcount(V::xor_(left_bytes[k], V::load(right_planes[k] + j0 + i))));
            if (bt) {  // Birchfield–Tomasi: min over the two images of the distance to the other's interval
                const T il = V::set1(a.left_grey[x]);
                const T lmin = V::set1(a.left_min[x]);
                const T lmax = V::set1(a.left_max[x]);
                const T ir = V::load(a.right_grey + j0 + i);
                const T rmin = V::load(a.right_min + j0 + i);
                const T rmax = V::load(a.right_max + j0 + i);
                const T d_left = V::max(V::subs(il, rmax), V::subs(rmin, il));
                const T d_right = V::max(V::subs(ir, lmax), V::subs(lmin, ir));
                c = V::min(V::adds(c, V::scale_q4(V::min(d_left, d_right), weight)), max_cost);
            }
            // A census alone counts at most 62 bits: below the clamp already.
            V::store(out + i, c);
        }
    }
}

void cost_row(const CostRowArgs& a) {
    switch (a.census_bytes) {  // 5x5 -> 3, 5x7 / 7x5 -> 5, 7x7 / 9x5 -> 6, 9x7 -> 8
        case 3: return cost_row_for<3>(a);
        case 5: return cost_row_for<5>(a);
        case 6: return cost_row_for<6>(a);
        case 8: return cost_row_for<8>(a);
        default: return cost_row_for<0>(a);
    }
}
