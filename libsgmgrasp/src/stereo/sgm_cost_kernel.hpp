// SGM stage: the matching cost of one row, C(x, d) = min(63, Hamming distance of the
// census descriptors + floor(BT · round(16 · bt_weight) / 16)), written once against the
// vector traits V: kLanes disparities of one pixel at a time, the census bytes of the
// left pixel broadcast, those of the reversed right row loaded (its disparities are
// consecutive in memory), and their distance a byte popcount or, where V::kNibbleTables,
// two nibble-table lookups (cost_row_nibbles).
// NOT an ordinary header: sgm_isa_portable.cpp, sgm_isa_avx2.cpp and sgm_isa_avx512.cpp
// each include it once, inside their instruction set's namespace (which defines the
// vector traits `V`, see sgm_lanes_portable.hpp) and, for the SIMD ones, inside its
// `#pragma GCC target(...)` region, so every function here is compiled for that
// instruction set. Hence no include guard and no includes: the including file has them.

// C = min(63, c + floor(BT · weight / 16)) for the census distances c of left pixel x and
// the right pixels at reversed indices j .. j + kLanes - 1 (Birchfield–Tomasi: the min
// over the two images of the distance to the other's interval).
inline typename V::T add_bt(const CostRowArgs& a, int x, int j, typename V::T c, typename V::U weight) {
    using T = typename V::T;
    const T il = V::set1(a.left_grey[x]);
    const T lmin = V::set1(a.left_min[x]);
    const T lmax = V::set1(a.left_max[x]);
    const T ir = V::load(a.right_grey + j);
    const T rmin = V::load(a.right_min + j);
    const T rmax = V::load(a.right_max + j);
    const T d_left = V::max(V::subs(il, rmax), V::subs(rmin, il));
    const T d_right = V::max(V::subs(ir, lmax), V::subs(lmin, ir));
    return V::min(V::adds(c, V::scale_q4(V::min(d_left, d_right), weight)), V::set1(uint8_t(kSgmMaxCost)));
}

// The nibble form (V::kNibbleTables), kVec vectors per pixel: the distance of census
// bytes l and r is kNibbleXorPopcount.row[l & 15][r & 15] + row[l >> 4][r >> 4]. Each right
// byte serves up to padded_d left pixels, so the right planes are split into their
// nibbles once per row (into a.nibbles); each left byte then picks its two table rows,
// and 32 cells of one byte cost two lookups and two adds, without the xor and the nibble
// split (and, shift, and) of the byte popcount. Same sums: the same costs. (L is V,
// taken as a parameter so that the instruction sets without these operations, which never
// call this, never compile it.)
template <int kCensusBytes, int kVec, typename L>
void cost_row_nibbles(const CostRowArgs& a) {
    using T = typename L::T;
    const int census_bytes = kCensusBytes > 0 ? kCensusBytes : a.census_bytes;
    const typename L::U weight = L::set1_16(uint16_t(a.bt_weight_q));
    const bool bt = a.bt_weight_q > 0;
    // Reversed right indices min_disparity + [0, span) serve the columns [x_begin, width).
    const int span = a.width - a.x_begin + a.padded_d - 1;
    const size_t stride = cost_row_nibble_stride(a.width, a.padded_d);
    for (int k = 0; k < census_bytes; ++k) {
        const uint8_t* right = a.right_planes[k] + a.min_disparity;
        uint8_t* low = a.nibbles + size_t(2 * k) * stride;
        uint8_t* high = low + stride;
        int j = 0;
        for (; j + L::kLanes <= span; j += L::kLanes) {
            const T r = L::load(right + j);
            L::store(low + j, L::low_nibbles(r));
            L::store(high + j, L::high_nibbles(r));
        }
        for (; j < span; ++j) low[j] = uint8_t(right[j] & 15), high[j] = uint8_t(right[j] >> 4);
    }
    for (int x = a.x_begin; x < a.width; ++x) {
        const int j0 = a.width - 1 - x;  // right pixel x - min_d - i: nibble index j0 + i
        T c[kVec];
        for (int v = 0; v < kVec; ++v) c[v] = L::set1(0);
        for (int k = 0; k < census_bytes; ++k) {
            const uint8_t l = a.left_planes[k][x];
            const T low_row = L::table16(kNibbleXorPopcount.row[l & 15]);
            const T high_row = L::table16(kNibbleXorPopcount.row[l >> 4]);
            const uint8_t* low = a.nibbles + size_t(2 * k) * stride + j0;
            const uint8_t* high = low + stride;
            for (int v = 0; v < kVec; ++v)
                c[v] = L::add(c[v], L::add(L::lookup16(low_row, L::load(low + v * L::kLanes)),
                                           L::lookup16(high_row, L::load(high + v * L::kLanes))));
        }
        uint8_t* out = a.cost + size_t(x) * size_t(a.padded_d);
        for (int v = 0; v < kVec; ++v)
            L::store(out + v * L::kLanes,
                     bt ? add_bt(a, x, j0 + a.min_disparity + v * L::kLanes, c[v], weight) : c[v]);
    }
}

// The byte-popcount form.
template <int kCensusBytes>
void cost_row_popcount(const CostRowArgs& a) {
    using T = typename V::T;
    const int census_bytes = kCensusBytes > 0 ? kCensusBytes : a.census_bytes;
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
            // A census alone counts at most 62 bits: below the clamp already.
            V::store(out + i, bt ? add_bt(a, x, j0 + i, c, weight) : c);
        }
    }
}

// kCensusBytes > 0 fixes the census size at compile time (0: a.census_bytes).
template <int kCensusBytes>
void cost_row_for(const CostRowArgs& a) {
    if constexpr (V::kNibbleTables) {
        switch (a.padded_d) {
            case 64: return cost_row_nibbles<kCensusBytes, 64 / V::kLanes, V>(a);
            case 128: return cost_row_nibbles<kCensusBytes, 128 / V::kLanes, V>(a);
            case 192: return cost_row_nibbles<kCensusBytes, 192 / V::kLanes, V>(a);
            default: return cost_row_nibbles<kCensusBytes, 256 / V::kLanes, V>(a);
        }
    } else {
        cost_row_popcount<kCensusBytes>(a);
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
