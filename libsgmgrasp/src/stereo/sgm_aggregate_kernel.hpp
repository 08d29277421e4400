// SGM stage: path aggregation of one image row along every path of a sweep, with the
// winner-takes-all fused in (it runs on each pixel whose S the row completes), and the
// adaptive P2 the paths are penalised with. Written once against the vector traits V.
// NOT an ordinary header: sgm_isa_portable.cpp, sgm_isa_avx2.cpp and sgm_isa_avx512.cpp
// each include it once, inside their instruction set's namespace (which defines the
// vector traits `V`, see sgm_lanes_portable.hpp) and, for the SIMD ones, inside its
// `#pragma GCC target(...)` region, so every function here is compiled for that
// instruction set. Hence no include guard and no includes: the including file has them.

// The path recursion for the kVec vectors of one pixel, in two halves so that the
// horizontal minima of several paths can be taken together (V::hmin4):
//   L(d) = C(d) + min(L'p(d), L'p(d-1) + P1, L'p(d+1) + P1, P2),  L' = L - min_d L,
// saturating, with the padding lanes (d >= num_disparities) forced to 255 so that they
// never win a min nor leak into real lanes. below/above are L'p(d-1) / L'p(d+1).
template <int kVec>
inline typename V::T path_lanes(const typename V::T* cost, const typename V::T* same,
                                const typename V::T* below, const typename V::T* above,
                                typename V::T p1, typename V::T p2, typename V::T* lanes) {
    for (int v = 0; v < kVec; ++v) {
        // min(below + P1, above + P1) = min(below, above) + P1 (saturation is monotonic).
        const typename V::T jump =
            V::min(V::min(same[v], p2), V::adds(V::min(below[v], above[v]), p1));
        lanes[v] = V::adds(cost[v], jump);
    }
    typename V::T lowest = lanes[0];
    for (int v = 1; v < kVec; ++v) lowest = V::min(lowest, lanes[v]);
    return lowest;  // per-lane minimum over the vectors; its horizontal min is min_d L
}

template <int kVec, bool kPad>
inline void normalise(const typename V::T* lanes, typename V::T minimum,
                      const typename V::T* pad, typename V::T* out) {
    for (int v = 0; v < kVec; ++v) {
        out[v] = V::subs(lanes[v], minimum);
        if (kPad) out[v] = V::or_(out[v], pad[v]);
    }
}

// minimum[i] = every lane set to the horizontal min of lowest[i], four at a time.
template <int kCount>
inline void splat_minima(const typename V::T* lowest, typename V::T* minimum) {
    int i = 0;
    for (; i + 4 <= kCount; i += 4)
        V::hmin4(lowest[i], lowest[i + 1], lowest[i + 2], lowest[i + 3], minimum + i);
    for (; i < kCount; ++i) minimum[i] = V::hmin_splat(lowest[i]);
}

// The lanes of S as the WTA sees them: uint8_t in T vectors (the single sweeps) or
// uint16_t in U vectors (the two sweeps), so that one wta_pixel serves both.
template <typename S>
struct SumLanes;
template <>
struct SumLanes<uint8_t> {
    using Vec = V::T;
    static constexpr int kLanes = V::kLanes;
    static Vec load(const uint8_t* p) { return V::load(p); }
    static Vec min(Vec a, Vec b) { return V::min(a, b); }
    static Vec or_(Vec a, Vec b) { return V::or_(a, b); }
    static Vec all_ones() { return V::set1(0xFF); }
    static uint16_t hmin(Vec a) { return V::hmin(a); }
    static int first_eq(Vec a, uint16_t value) { return V::first_eq(a, uint8_t(value)); }
    static void keep_lower_or_equal(Vec s, Vec index, uint8_t* min, uint8_t* arg) {
        V::keep_lower_or_equal(s, index, min, arg);
    }
};
template <>
struct SumLanes<uint16_t> {
    using Vec = V::U;
    static constexpr int kLanes = V::kLanes / 2;
    static Vec load(const uint16_t* p) { return V::load16(p); }
    static Vec min(Vec a, Vec b) { return V::min16(a, b); }
    static Vec or_(Vec a, Vec b) { return V::or16(a, b); }
    static Vec all_ones() { return V::set1_16(0xFFFF); }
    static uint16_t hmin(Vec a) { return V::hmin16(a); }
    static int first_eq(Vec a, uint16_t value) { return V::first_eq16(a, value); }
    static void keep_lower_or_equal(Vec s, Vec index, uint16_t* min, uint16_t* arg) {
        V::keep_lower_or_equal16(s, index, min, arg);
    }
};

// The WTA of pixel x from its complete S (sum: in registers, s: the same in memory;
// kVec vectors of 8-bit lanes' worth), called right to left. Right pixel x - min_d - i
// keeping the lowest-or-equal S(x, i) and its i therefore keeps the first minimum in
// increasing x (all padded lanes: those past the pixel's range only touch right pixels
// left of the image, never read). Padding lanes (>= num_disparities) are all ones, so
// they take no part: 8-bit S has 255 there already (the saturated sum of padded L'),
// 16-bit S gets 0xFFFF, above every sum and the kNoRightMatch fill. Then the left WTA
// over the lanes inside the image; in 8 bits 255 means "255 or more", so a pixel whose
// lowest S is 255 has no winner, and with a.unique_bound the uniqueness test is done
// here (see WtaRow).
template <int kVec, typename S, bool kPad>
[[gnu::always_inline]] inline void wta_pixel(const WtaRow<S>& a, int x,
                                             const typename SumLanes<S>::Vec* sum, const S* s,
                                             const typename SumLanes<S>::Vec* index) {
    using L = SumLanes<S>;
    using Vec = typename L::Vec;
    constexpr bool kBytes = sizeof(S) == 1;
    constexpr int kCount = kVec * V::kLanes / L::kLanes;  // vectors per pixel
    constexpr size_t dp = size_t(kVec) * V::kLanes;
    const int D = a.num_disparities;
    a.best[x] = -1;
    const int lanes = std::min(D, x - a.min_disparity + 1);  // right pixel inside the image
    if (lanes <= 0) return;
    const size_t right = size_t(a.width - 1 - x + a.min_disparity);
    Vec v[kCount];
    for (int k = 0; k < kCount; ++k) {
        const size_t o = size_t(k) * L::kLanes;
        v[k] = sum[k];
        if constexpr (!kBytes && kPad) v[k] = L::or_(v[k], L::load(a.exclude + (dp - size_t(D)) + o));
        L::keep_lower_or_equal(v[k], index[k], a.right_min + right + o, a.right_arg + right + o);
    }
    if (lanes < D && !a.full_strip) return;

    if (lanes < D)  // lanes past the range
        for (int k = 0; k < kCount; ++k)
            v[k] = L::or_(v[k], L::load(a.exclude + (dp - size_t(lanes)) + size_t(k) * L::kLanes));
    Vec lowest = v[0];
    for (int k = 1; k < kCount; ++k) lowest = L::min(lowest, v[k]);
    const uint16_t cost = L::hmin(lowest);
    if (kBytes && cost == 0xFF) return;
    int i = -1;
    for (int k = 0; k < kCount && i < 0; ++k) {
        const int lane = L::first_eq(v[k], cost);
        if (lane >= 0) i = k * L::kLanes + lane;
    }
    a.best[x] = int16_t(i);
    a.best_cost[x] = cost;
    a.second_cost[x] = kNoSecond;
    a.below_cost[x] = i > 0 ? s[i - 1] : uint16_t(0);
    a.above_cost[x] = i + 1 < lanes ? s[i + 1] : uint16_t(0);
    // The lowest S with |lane - i| > 1: lanes i-1..i+1 masked by the sliding window.
    if (std::min(lanes - 1, i + 1) - std::max(0, i - 1) + 1 == lanes) return;
    const S* window = a.window + (dp + 1 - size_t(i));
    lowest = L::all_ones();
    for (int k = 0; k < kCount; ++k)
        lowest = L::min(lowest, L::or_(v[k], L::load(window + size_t(k) * L::kLanes)));
    if constexpr (kBytes) {
        if (a.unique_bound) {
            // Only the uniqueness test needs the second best: it fails when some lane
            // lies below the bound, which a compare tells without the horizontal minimum.
            const uint16_t bound = a.unique_bound[cost];
            if (bound > 0xFF || V::any_lt(lowest, V::set1(uint8_t(bound)))) a.best[x] = -1;
            return;
        }
    }
    a.second_cost[x] = L::hmin(lowest);  // all ones: kNoSecond (16-bit) or 255
}

// Aggregates one row along every path of one sweep (see AggregateRow) and adds the
// L' of all of them to S: the horizontal path, kDirs paths from the previous row and,
// with kTrail, a trailing right-to-left path on another row. kBytes = padded
// disparities / 64. Sum = uint16_t: S is exact; uint8_t: S = min(255, sum of L'),
// saturating adds without widening (the single sweep).
template <int kBytes, bool kPad, typename Sum, int kDirs, bool kTrail>
void aggregate_row(const AggregateRow& a) {
    using T = typename V::T;
    using U = typename V::U;
    constexpr bool kBytesSum = std::is_same_v<Sum, uint8_t>;
    constexpr int kVec = kBytes * 64 / V::kLanes;
    // Path slots: 0 horizontal, 1..kDirs from the previous row, then the trailing one.
    constexpr int kPaths = 1 + kDirs + (kTrail ? 1 : 0);
    constexpr int kTrailSlot = 1 + kDirs;
    const int width = a.width;
    const size_t dp = size_t(kBytes) * 64;
    const T p1 = V::set1(uint8_t(a.p1));
    T pad[kVec];
    for (int v = 0; v < kVec; ++v) pad[v] = V::load(a.pad_mask + v * V::kLanes);
    const T guard = V::set1(0xFF);

    // The horizontal paths live in registers: their predecessor is the previous pixel.
    T horizontal[kVec], trail[kVec];
    for (int v = 0; v < kVec; ++v) horizontal[v] = trail[v] = V::set1(0);
    // The WTA of every pixel whose S this call completes, in the width of Sum.
    const WtaRow<Sum>* wta = nullptr;
    if constexpr (kBytesSum) wta = a.wta;
    else wta = a.wta16;
    using Lanes = SumLanes<Sum>;
    typename Lanes::Vec index[kVec * V::kLanes / Lanes::kLanes];
    for (size_t k = 0; k < std::size(index); ++k) index[k] = Lanes::load(kLaneIndices<Sum>.v + k * Lanes::kLanes);
    auto shifted = [&](const T* state, T* below, T* above) {
        for (int v = 0; v < kVec; ++v) {
            below[v] = V::shift_in_low(v == 0 ? guard : state[v - 1], state[v]);
            above[v] = V::shift_in_high(state[v], v == kVec - 1 ? guard : state[v + 1]);
        }
    };

    const int x_begin = a.x_begin;
    for (int step = 0; step < width - x_begin; ++step) {
        const int x = a.reverse ? width - 1 - step : x_begin + step;
        const int xt = width - 1 - step;  // trailing path (right to left on its row)
        T lanes[kPaths][kVec], lowest[kPaths], minimum[kPaths];

        T cost[kVec];
        for (int v = 0; v < kVec; ++v) cost[v] = V::load(a.cost + size_t(x) * dp + v * V::kLanes);
        {
            T below[kVec], above[kVec];
            shifted(horizontal, below, above);
            lowest[0] = path_lanes<kVec>(cost, horizontal, below, above, p1,
                                         V::set1(a.p2[kDirs][x]), lanes[0]);
        }
        for (int k = 0; k < kDirs; ++k) {
            const uint8_t* pred = a.pred[k] + ptrdiff_t(x - a.pred_dx[k]) * ptrdiff_t(a.pixel_stride);
            T same[kVec], below[kVec], above[kVec];
            for (int v = 0; v < kVec; ++v) {
                same[v] = V::load(pred + v * V::kLanes);
                below[v] = V::load(pred + v * V::kLanes - 1);
                above[v] = V::load(pred + v * V::kLanes + 1);
            }
            lowest[1 + k] = path_lanes<kVec>(cost, same, below, above, p1, V::set1(a.p2[k][x]),
                                             lanes[1 + k]);
        }
        if constexpr (kTrail) {
            T trail_cost[kVec], below[kVec], above[kVec];
            for (int v = 0; v < kVec; ++v)
                trail_cost[v] = V::load(a.trail_cost + size_t(xt) * dp + v * V::kLanes);
            shifted(trail, below, above);
            lowest[kTrailSlot] = path_lanes<kVec>(trail_cost, trail, below, above, p1,
                                                  V::set1(a.trail_p2[xt]), lanes[kTrailSlot]);
        }

        splat_minima<kPaths>(lowest, minimum);

        U acc[2 * kVec];  // S of this pixel: 16-bit
        T acc8[kVec];     // or 8-bit
        normalise<kVec, kPad>(lanes[0], minimum[0], pad, horizontal);
        for (int v = 0; v < kVec; ++v) {
            if constexpr (kBytesSum) acc8[v] = horizontal[v];
            else V::widen(horizontal[v], acc[2 * v], acc[2 * v + 1]);
        }
        for (int k = 0; k < kDirs; ++k) {
            T out[kVec];
            normalise<kVec, kPad>(lanes[1 + k], minimum[1 + k], pad, out);
            uint8_t* dst = a.out[k] + size_t(x) * a.pixel_stride;
            for (int v = 0; v < kVec; ++v) {
                V::store(dst + v * V::kLanes, out[v]);
                if constexpr (kBytesSum) {
                    acc8[v] = V::adds(acc8[v], out[v]);
                } else {
                    U lo, hi;
                    V::widen(out[v], lo, hi);
                    acc[2 * v] = V::add16(acc[2 * v], lo);
                    acc[2 * v + 1] = V::add16(acc[2 * v + 1], hi);
                }
            }
        }
        if constexpr (kTrail) {
            normalise<kVec, kPad>(lanes[kTrailSlot], minimum[kTrailSlot], pad, trail);
            Sum* sum = static_cast<Sum*>(a.trail_sum) + size_t(xt) * dp;
            T total[kVec];
            for (int v = 0; v < kVec; ++v) {
                if constexpr (kBytesSum) {
                    uint8_t* s = sum + v * V::kLanes;
                    total[v] = V::adds(trail[v], V::load(s));
                    V::store(s, total[v]);
                } else {
                    U lo, hi;
                    V::widen(trail[v], lo, hi);
                    uint16_t* s = sum + 2 * v * (V::kLanes / 2);
                    V::store16(s, V::add16(lo, V::load16(s)));
                    V::store16(s + V::kLanes / 2, V::add16(hi, V::load16(s + V::kLanes / 2)));
                }
            }
            if constexpr (kBytesSum)
                if (wta) wta_pixel<kVec, Sum, kPad>(*wta, xt, total, sum, index);
        }

        if (a.sum_mode == SumMode::kNone) continue;
        Sum* sum = static_cast<Sum*>(a.sum) + size_t(x) * dp;
        if constexpr (kBytesSum) {
            const uint8_t* sum_in = static_cast<const uint8_t*>(a.sum_in) + size_t(x) * dp;
            for (int v = 0; v < kVec; ++v) {
                if (a.sum_mode == SumMode::kAdd) acc8[v] = V::adds(acc8[v], V::load(sum_in + v * V::kLanes));
                V::store(sum + v * V::kLanes, acc8[v]);
            }
            if (!kTrail && wta) wta_pixel<kVec, Sum, kPad>(*wta, x, acc8, sum, index);
        } else if (a.sum_mode == SumMode::kStream) {
            for (int u = 0; u < 2 * kVec; ++u) V::stream16(sum + u * (V::kLanes / 2), acc[u]);
        } else if (a.sum_mode == SumMode::kStore) {
            for (int u = 0; u < 2 * kVec; ++u) V::store16(sum + u * (V::kLanes / 2), acc[u]);
        } else {
            const uint16_t* sum_in = static_cast<const uint16_t*>(a.sum_in) + size_t(x) * dp;
            for (int u = 0; u < 2 * kVec; ++u) {
                acc[u] = V::add16(acc[u], V::load16(sum_in + u * (V::kLanes / 2)));
                V::store16(sum + u * (V::kLanes / 2), acc[u]);
            }
            if (wta) wta_pixel<kVec, Sum, kPad>(*wta, x, acc, sum, index);
        }
    }
    V::fence();
}

// The instantiation for a sweep: padded disparity count (a multiple of 64 up to 256),
// whether it pads, and its paths. The single sweep (8-bit S) runs the horizontal path
// plus the 1 (3 paths) or 3 (5 paths) from above, with a trailing one after its first
// output row, and its last row the horizontal path alone; the two-sweep path sets
// (16-bit S) 1, 3 or 7 paths besides the horizontal.
template <int kBytes, bool kPad>
AggregateRowFn aggregate_row_paths(bool bytes_sum, int dirs, bool trailing) {
    if (bytes_sum) {
        if (trailing)
            return dirs == 1 ? aggregate_row<kBytes, kPad, uint8_t, 1, true>
                             : aggregate_row<kBytes, kPad, uint8_t, 3, true>;
        return dirs == 3   ? aggregate_row<kBytes, kPad, uint8_t, 3, false>
               : dirs == 1 ? aggregate_row<kBytes, kPad, uint8_t, 1, false>
                           : aggregate_row<kBytes, kPad, uint8_t, 0, false>;
    }
    return dirs == 1   ? aggregate_row<kBytes, kPad, uint16_t, 1, false>
           : dirs == 3 ? aggregate_row<kBytes, kPad, uint16_t, 3, false>
                       : aggregate_row<kBytes, kPad, uint16_t, 7, false>;
}

inline AggregateRowFn aggregate_row_for(int padded_d, bool padded, bool bytes_sum, int dirs,
                                        bool trailing) {
    switch (padded_d / 64) {
        case 1: return padded ? aggregate_row_paths<1, true>(bytes_sum, dirs, trailing)
                              : aggregate_row_paths<1, false>(bytes_sum, dirs, trailing);
        case 2: return padded ? aggregate_row_paths<2, true>(bytes_sum, dirs, trailing)
                              : aggregate_row_paths<2, false>(bytes_sum, dirs, trailing);
        case 3: return padded ? aggregate_row_paths<3, true>(bytes_sum, dirs, trailing)
                              : aggregate_row_paths<3, false>(bytes_sum, dirs, trailing);
        default: return padded ? aggregate_row_paths<4, true>(bytes_sum, dirs, trailing)
                               : aggregate_row_paths<4, false>(bytes_sum, dirs, trailing);
    }
}

// Adaptive P2 between n pixels and their predecessors along a path:
// max(P1, P2·32 / (32 + |ΔI|)) (Hirschmüller's adaptation, bounded below by P1).
// The float division gives the integer quotient exactly: P2·32 <= 6144 and the
// divisor is in [32, 287], so a non-integer quotient is >= 1/287 away from an integer,
// far more than the float rounding error; that keeps every instruction set identical.
void adaptive_p2_row(const uint8_t* grey, const uint8_t* pred, int n, int p1, int p2,
                     uint8_t* out) {
    const float numerator = float(p2 * 32);
    for (int i = 0; i < n; ++i) {
        const int gradient = std::abs(int(grey[i]) - int(pred[i]));
        out[i] = uint8_t(std::max(p1, int(numerator / float(32 + gradient))));
    }
}
