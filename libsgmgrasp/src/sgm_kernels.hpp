// SGM path aggregation of one image row, written once against a small vector-traits
// type `V` and compiled once per instruction set. NOT an ordinary header: sgm.cpp
// includes it several times, each time inside its own namespace that first defines
// `V` (portable arrays, AVX2, AVX-512BW) and, for the SIMD ones, inside a
// `#pragma GCC target(...)` region, so every function here is compiled for that
// instruction set. Hence no include guard. Needs <cstdint>, <cstddef>, <type_traits>,
// AggregateRow, WtaRow, FinishRow, kNoSecond and kLaneIndices (sgm.cpp) in scope.
//
// V provides: kLanes (uint8 lanes per vector), T (vector of uint8), U (vector of
// kLanes / 2 uint16), load/store (unaligned), set1, adds/subs (saturating u8), min, or_,
// shift_in_low(prev, a) = {prev[last], a[0..last-1]}, shift_in_high(a, next) =
// {a[1..last], next[0]}, hmin (horizontal min), hmin_splat (every lane = the horizontal
// min), hmin4 (hmin_splat of four vectors at once), widen (u8 -> two U, lane order kept),
// add16, load16, store16, stream16 (non-temporal store to 64-byte aligned memory),
// fence (orders the streaming stores), first_eq (index of the first lane equal to a
// value, -1 if none), keep_lower_or_equal(s, i, min, arg) (where s <= min[lane]:
// min[lane] = s, arg[lane] = i), set_where_less(acc, a, b, bits) = acc | (a < b ? bits : 0) (bits not
// yet set in acc), any_lt(a, b) (some lane of a below b's) and reverse (lane order
// reversed); on U: set1_16, min16, or16, hmin16, first_eq16 and keep_lower_or_equal16,
// the 16-bit counterparts. Comparisons are unsigned.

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

// The scalar stages below are plain C++ here so that each instruction set gets its
// own auto-vectorised copy.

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

// Uniqueness, left-right check and sub-pixel fit of one row from its WTA (see
// FinishRow), in blocks of kBlock pixels with GCC vector extensions: the same float
// operations in the same order as the scalar definition (reference_sgm in the tests),
// so every instruction set gives the same bits.
void finish_row(const FinishRow& a) {
    constexpr int kBlock = 16;
    using Floats = float __attribute__((vector_size(4 * kBlock)));
    using Ints = int32_t __attribute__((vector_size(4 * kBlock)));
    using Shorts = int16_t __attribute__((vector_size(2 * kBlock)));
    using Words = uint16_t __attribute__((vector_size(2 * kBlock)));
    // (An out-parameter: returning a 64-byte vector from a baseline-ISA function would
    // change the psABI.)
    auto load_ints = [](const auto* p, Ints& out) {
        using Vec = std::conditional_t<std::is_signed_v<std::remove_pointer_t<decltype(p)>>, Shorts, Words>;
        Vec v;
        std::memcpy(&v, p, sizeof v);
        out = __builtin_convertvector(v, Ints);
    };
    Ints lane;
    for (int j = 0; j < kBlock; ++j) lane[j] = j;
    const float keep = 1.0f - a.uniqueness_ratio;
    for (int x0 = 0; x0 < a.width; x0 += kBlock) {
        Ints best, best_i, second_i, right_best, below, above;
        load_ints(a.best + x0, best);
        load_ints(a.best_cost + x0, best_i);
        load_ints(a.second_cost + x0, second_i);
        load_ints(a.right_best + x0, right_best);
        load_ints(a.below_cost + x0, below);
        load_ints(a.above_cost + x0, above);
        const Floats best_cost = __builtin_convertvector(best_i, Floats);
        const Floats second = __builtin_convertvector(second_i, Floats);
        const Ints has_second = second_i != int(kNoSecond);
        Ints valid = best >= 0;
        if (a.uniqueness_ratio > 0.0f) valid &= ~(has_second & (best_cost > keep * second));
        if (a.lr_check) {
            const Ints step = right_best - best;
            valid &= (step < 0 ? -step : step) <= a.lr_max_diff;
        }
        Floats d = __builtin_convertvector(a.min_disparity + best, Floats);
        if (a.subpixel) {
            const Ints x = x0 + lane;
            const Ints lanes_end = (x - a.min_disparity + 1 < a.num_disparities
                                        ? x - a.min_disparity + 1
                                        : a.num_disparities) - 1;
            const Ints slope = (below > above ? below : above) - best_i;
            const Ints fit = (best > 0) & (best < lanes_end) & (slope > 0);
            const Floats offset = 0.5f * __builtin_convertvector(below - above, Floats) /
                                  __builtin_convertvector(fit ? slope : 1, Floats);
            d = fit ? d + offset : d;
        }
        // 0 means invalid, so a match at infinity is reported as 1/16 px (rc_visard).
        const Floats zero = {};
        const Floats out = valid ? (d < 0.0625f ? 0.0625f : d) : zero;
        // Whole blocks as one store (a constant size); the row's last block in part.
        const size_t bytes = size_t(std::min(kBlock, a.width - x0)) * sizeof(float);
        if (bytes == sizeof out) std::memcpy(a.disparity + x0, &out, sizeof out);
        else std::memcpy(a.disparity + x0, &out, bytes);
        if (!a.confidence) continue;
        const Ints ratio_defined = (second > 0.0f) & has_second;
        const Floats ratio = 1.0f - best_cost / (ratio_defined ? second : 1.0f);
        const Floats clamped = ratio < 0.0f ? 0.0f : (1.0f < ratio ? 1.0f : ratio);
        const Floats conf = valid ? (ratio_defined ? clamped : 1.0f) : zero;
        if (bytes == sizeof conf) std::memcpy(a.confidence + x0, &conf, sizeof conf);
        else std::memcpy(a.confidence + x0, &conf, bytes);
    }
}

// 3x3 median over the valid (non-zero) pixels of the window, for each valid pixel and
// for each invalid one whose window holds at least kMedianFillCount valid pixels (a
// pinhole inside a matched surface closes, as under the median that OpenCV SGBM and
// libSGM run over the raw disparity, while edges of wider holes stay); rows
// [y_begin, y_end) of dst from src, a (width + 2) x (height + 2) copy of the image
// with a border of invalid pixels (and 16 floats of slack after it). Upper median
// for an even count: always one of the inputs, so integer disparities stay integers.
// Pixels go in blocks of kBlock lanes: invalid neighbours become +FLT_MAX (sorted
// last), a sorting network puts the 5 lowest of the 9 values of every lane in order at
// once (vectorisable min/max), and lane i takes sorted[valid_count / 2] (<= 4).
// The 25-comparator sorting network for 9 inputs (Floyd; Knuth, TAOCP 5.3.4) less the
// 3 comparators that only order the 4 highest: (i, j) puts the lower value in i.
constexpr std::pair<int, int> kMedianNetwork[] = {
    {0, 3}, {1, 7}, {2, 5}, {4, 8}, {0, 7}, {2, 4}, {3, 8}, {5, 6}, {0, 2}, {1, 3}, {4, 5},
    {7, 8}, {1, 4}, {3, 6}, {5, 7}, {0, 1}, {2, 4}, {3, 5}, {2, 3}, {4, 5}, {1, 2}, {3, 4}};

void median3_rows(const float* src, int width, int height, int y_begin, int y_end, float* dst,
                  size_t dst_stride) {
    // GCC vector extensions: one zmm, two ymm or four xmm registers per block.
    constexpr int kBlock = 16;
    using Floats = float __attribute__((vector_size(4 * kBlock)));
    using Ints = int32_t __attribute__((vector_size(4 * kBlock)));
    Floats invalid;
    for (int i = 0; i < kBlock; ++i) invalid[i] = std::numeric_limits<float>::max();
    const Floats zero = invalid - invalid;
    const size_t padded_w = size_t(width) + 2;
    for (int y = y_begin; y < y_end; ++y) {
        for (int x0 = 0; x0 < width; x0 += kBlock) {
            Floats v[9];
            Ints valid = {};
            for (int k = 0; k < 9; ++k) {
                Floats row;
                std::memcpy(&row, src + size_t(y + k / 3) * padded_w + size_t(x0 + k % 3), sizeof row);
                const Ints present = row != zero;  // -1 where valid
                v[k] = present ? row : invalid;
                valid -= present;
            }
            // Fully unrolled so that v stays in registers.
#pragma GCC unroll 22
            for (const auto& [i, j] : kMedianNetwork) {
                const Floats lo = v[j] < v[i] ? v[j] : v[i];
                v[j] = v[j] < v[i] ? v[i] : v[j];
                v[i] = lo;
            }
            const Ints rank = valid / 2;  // 0..4
            Floats median = v[0];
            for (int r = 1; r <= 4; ++r) median = rank == r ? v[r] : median;
            float* out = dst + size_t(y) * dst_stride + x0;
            const float* centre = src + size_t(y + 1) * padded_w + size_t(x0 + 1);
            const int lanes = std::min(kBlock, width - x0);
            for (int i = 0; i < lanes; ++i)
                if (centre[i] != 0.0f || valid[i] >= kMedianFillCount) out[i] = median[i];
        }
    }
}

// Census byte-planes of rows [y_begin, y_end) (see census_byte_planes in sgm.hpp),
// kLanes pixels at a time: the 8 comparisons of one plane accumulate in a register.
void census_planes(const uint8_t* image, size_t stride, int width, int height, int cw,
                   int ch, int y_begin, int y_end, bool reverse, size_t plane_row_length,
                   uint8_t* planes, size_t plane_size) {
    using T = typename V::T;
    const int rx = cw / 2, ry = ch / 2;
    const int blocks = (width + V::kLanes - 1) / V::kLanes;
    const size_t block_w = size_t(blocks) * V::kLanes;
    // Replicate-padded rows (plus slack for the last block's loads) and the planes of
    // one row, block_w bytes each.
    const size_t padded_w = block_w + 2 * size_t(rx);
    const int num_planes = (cw * ch - 1 + 7) / 8;
    std::vector<uint8_t> row_buf(padded_w * size_t(ch) + block_w * size_t(num_planes));
    uint8_t* const bits = row_buf.data() + padded_w * size_t(ch);
    // A ring of ch padded rows: image row sy lives in slot sy % ch, so each output row
    // pads one new image row (clamped rows repeat at the borders).
    std::vector<const uint8_t*> rows(ch);
    std::vector<int> slot_row(size_t(ch), -1);
    auto padded_row = [&](int sy) {
        uint8_t* dst = row_buf.data() + size_t(sy % ch) * padded_w;
        if (slot_row[size_t(sy % ch)] != sy) {
            const uint8_t* src = image + size_t(sy) * stride;
            std::memset(dst, src[0], size_t(rx));
            std::memcpy(dst + rx, src, size_t(width));
            std::memset(dst + rx + width, src[width - 1], padded_w - size_t(rx) - size_t(width));
            slot_row[size_t(sy % ch)] = sy;
        }
        return static_cast<const uint8_t*>(dst);
    };
    // Neighbour n (raster order, centre skipped) at window row / column (n_row, n_col);
    // each row, its pixels start at neighbour_row[n] + n_col[n].
    const int neighbours = cw * ch - 1;
    std::vector<int> n_row, n_col;
    for (int wy = 0; wy < ch; ++wy)
        for (int wx = 0; wx < cw; ++wx)
            if (wy != ry || wx != rx) n_row.push_back(wy), n_col.push_back(wx);
    std::vector<const uint8_t*> neighbour_row(static_cast<size_t>(neighbours));
    T bit[8];
    for (int b = 0; b < 8; ++b) bit[b] = V::set1(uint8_t(1u << b));
    for (int y = y_begin; y < y_end; ++y) {
        for (int r = 0; r < ch; ++r) rows[r] = padded_row(std::clamp(y - ry + r, 0, height - 1));
        for (int n = 0; n < neighbours; ++n) neighbour_row[size_t(n)] = rows[n_row[n]] + n_col[n];
        const uint8_t* const* neighbour_px = neighbour_row.data();
        for (int b = 0; b < blocks; ++b) {
            const size_t x0 = size_t(b) * V::kLanes;
            const T centre = V::load(rows[ry] + rx + x0);
            for (int k = 0; k < num_planes; ++k) {
                const int n0 = 8 * k, count = std::min(8, neighbours - n0);
                T acc = V::set1(0);
                if (count == 8) {  // whole planes unrolled: the bits stay in registers
#pragma GCC unroll 8
                    for (int i = 0; i < 8; ++i)
                        acc = V::set_where_less(acc, V::load(neighbour_px[n0 + i] + x0), centre, bit[i]);
                } else {
                    for (int i = 0; i < count; ++i)
                        acc = V::set_where_less(acc, V::load(neighbour_px[n0 + i] + x0), centre, bit[i]);
                }
                // Left planes: whole blocks straight into the output row.
                uint8_t* out = planes + size_t(k) * plane_size + size_t(y) * plane_row_length + x0;
                if (!reverse && int(x0) + V::kLanes <= width) V::store(out, acc);
                else V::store(bits + size_t(k) * block_w + x0, acc);
            }
        }
        for (int k = 0; k < num_planes; ++k) {
            const uint8_t* src = bits + size_t(k) * block_w;
            uint8_t* out = planes + size_t(k) * plane_size + size_t(y) * plane_row_length;
            if (!reverse) {
                const size_t whole = size_t(width) / V::kLanes * V::kLanes;  // stored already
                std::memcpy(out + whole, src + whole, size_t(width) - whole);
                continue;
            }
            // Whole reversed blocks from the right end; the leftover head pixel by pixel.
            int x = 0;
            for (; x + V::kLanes <= width; x += V::kLanes)
                V::store(out + (width - x - V::kLanes), V::reverse(V::load(src + x)));
            for (; x < width; ++x) out[width - 1 - x] = src[x];
        }
    }
}

