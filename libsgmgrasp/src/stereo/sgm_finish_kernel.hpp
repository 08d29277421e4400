// SGM stage: uniqueness, left-right check and sub-pixel fit of one row from its WTA.
// Plain C++ with GCC vector extensions, so that each instruction set gets its own
// vectorised copy.
// NOT an ordinary header: sgm_isa_portable.cpp, sgm_isa_avx2.cpp and sgm_isa_avx512.cpp
// each include it once, inside their instruction set's namespace (which defines the
// vector traits `V`, see sgm_lanes_portable.hpp) and, for the SIMD ones, inside its
// `#pragma GCC target(...)` region, so every function here is compiled for that
// instruction set. Hence no include guard and no includes: the including file has them.

// Uniqueness, left-right check and sub-pixel fit of one row from its WTA (see
// FinishRow), in blocks of kBlock pixels with GCC vector extensions: the same float
// operations in the same order as the scalar definition (reference_sgm in the tests),
// so every instruction set gives the same bits.
void finish_row(const FinishRow& a) {
    // One native register of floats per block (16 in a zmm, 8 in a ymm, 4 in an xmm), as in
    // median3_rows: with 16 lanes on AVX2, GCC split every operation and spilled the halves
    // lane by lane (2114 instructions against 265; 5.5 % of a sample's time against 0.6 %).
    constexpr int kBlock = V::kLanes / 4;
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
