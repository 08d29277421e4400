// AVX2 vector traits: 32 lanes of uint8 in a __m256i. Included by sgm_isa_avx2.cpp only,
// inside its `#pragma GCC target("avx2")` region.
// The operations are those listed in sgm_lanes_portable.hpp.
#pragma once

#include <immintrin.h>

#include <cstdint>

#include "stereo/sgm_lanes_hmin.hpp"

namespace sgg::detail::avx2 {

struct V {
    static constexpr int kLanes = 32;
    // The census cost by nibble tables (sgm_cost_kernel.hpp): with the right rows split into
    // nibbles once, a census byte's distance is two vpshufb, without the xor and the split.
    static constexpr bool kNibbleTables = true;
    using T = __m256i;
    using U = __m256i;
    static T load(const uint8_t* p) { return _mm256_loadu_si256((const __m256i*)p); }
    static void store(uint8_t* p, T t) { _mm256_storeu_si256((__m256i*)p, t); }
    static T set1(uint8_t v) { return _mm256_set1_epi8(char(v)); }
    static T adds(T a, T b) { return _mm256_adds_epu8(a, b); }
    static T subs(T a, T b) { return _mm256_subs_epu8(a, b); }
    static T min(T a, T b) { return _mm256_min_epu8(a, b); }
    static T or_(T a, T b) { return _mm256_or_si256(a, b); }
    static T add(T a, T b) { return _mm256_add_epi8(a, b); }
    static T max(T a, T b) { return _mm256_max_epu8(a, b); }
    static T xor_(T a, T b) { return _mm256_xor_si256(a, b); }
    static T popcount(T v) {  // nibble lookups
        const __m256i lut = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1,
                                             2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
        const __m256i nibble = _mm256_set1_epi8(0x0F);
        const __m256i lo = _mm256_and_si256(v, nibble);
        const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(v, 4), nibble);
        return _mm256_add_epi8(_mm256_shuffle_epi8(lut, lo), _mm256_shuffle_epi8(lut, hi));
    }
    static T scale_q4(T a, U weight) {  // unpack and packus work per 128-bit lane: order kept
        const __m256i zero = _mm256_setzero_si256();
        const __m256i lo = _mm256_srli_epi16(_mm256_mullo_epi16(_mm256_unpacklo_epi8(a, zero), weight), 4);
        const __m256i hi = _mm256_srli_epi16(_mm256_mullo_epi16(_mm256_unpackhi_epi8(a, zero), weight), 4);
        return _mm256_packus_epi16(lo, hi);
    }
    static T and_(T a, T b) { return _mm256_and_si256(a, b); }
    static T low_nibbles(T v) { return _mm256_and_si256(v, _mm256_set1_epi8(0x0F)); }
    static T high_nibbles(T v) { return _mm256_and_si256(_mm256_srli_epi16(v, 4), _mm256_set1_epi8(0x0F)); }
    // A 16-byte table (16-byte aligned) in both 128-bit halves, and its entries at `index`
    // (lanes < 16).
    static T table16(const uint8_t* table) {
        return _mm256_broadcastsi128_si256(_mm_load_si128(reinterpret_cast<const __m128i*>(table)));
    }
    static T lookup16(T table, T index) { return _mm256_shuffle_epi8(table, index); }
    static T reverse(T a) {  // bytes within each 128-bit lane, then the two lanes
        const __m256i r = _mm256_shuffle_epi8(
            a, _mm256_setr_epi8(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 15, 14, 13,
                                12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0));
        return _mm256_permute4x64_epi64(r, 0x4E);
    }
    static T shift_in_low(T prev, T a) {
        return _mm256_alignr_epi8(a, _mm256_permute2x128_si256(prev, a, 0x21), 15);
    }
    static T shift_in_high(T a, T next) {
        return _mm256_alignr_epi8(_mm256_permute2x128_si256(a, next, 0x21), a, 1);
    }
    static uint8_t hmin(T a) { return uint8_t(x86::horizontal_min_u8(a)); }
    static T hmin_splat(T a) { return _mm256_broadcastb_epi8(x86::horizontal_min_u8_lane0(a)); }
    static void hmin4(T a, T b, T c, T d, T* out) {
        out[0] = hmin_splat(a), out[1] = hmin_splat(b), out[2] = hmin_splat(c), out[3] = hmin_splat(d);
    }
    static void widen(T a, U& lo, U& hi) {
        lo = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(a));
        hi = _mm256_cvtepu8_epi16(_mm256_extracti128_si256(a, 1));
    }
    static U add16(U a, U b) { return _mm256_add_epi16(a, b); }
    static U load16(const uint16_t* p) { return _mm256_loadu_si256((const __m256i*)p); }
    static void store16(uint16_t* p, U u) { _mm256_storeu_si256((__m256i*)p, u); }
    static U set1_16(uint16_t v) { return _mm256_set1_epi16(int16_t(v)); }
    static U min16(U a, U b) { return _mm256_min_epu16(a, b); }
    static U or16(U a, U b) { return _mm256_or_si256(a, b); }
    static uint16_t hmin16(U a) { return x86::horizontal_min_u16(a); }
    static int first_eq16(U a, uint16_t value) {
        const unsigned m = unsigned(_mm256_movemask_epi8(_mm256_cmpeq_epi16(a, set1_16(value))));
        return m ? __builtin_ctz(m) / 2 : -1;
    }
    static void keep_lower_or_equal16(U s, U index, uint16_t* min, uint16_t* arg) {
        const U m = load16(min);
        const U lower = _mm256_min_epu16(s, m);
        store16(min, lower);
        store16(arg, _mm256_blendv_epi8(load16(arg), index, _mm256_cmpeq_epi16(lower, s)));
    }
    static void stream16(uint16_t* p, U u) { _mm256_stream_si256((__m256i*)p, u); }
    static void fence() { _mm_sfence(); }
    static int first_eq(T a, uint8_t value) {
        const unsigned m = unsigned(_mm256_movemask_epi8(_mm256_cmpeq_epi8(a, set1(value))));
        return m ? __builtin_ctz(m) : -1;
    }
    static T lt(T a, T b) {  // unsigned: flip the sign bits for the signed compare
        const __m256i bias = _mm256_set1_epi8(char(0x80));
        return _mm256_cmpgt_epi8(_mm256_xor_si256(b, bias), _mm256_xor_si256(a, bias));
    }
    static T select(T mask, T a, T b) { return _mm256_blendv_epi8(b, a, mask); }
    static void keep_lower_or_equal(T s, T index, uint8_t* min, uint8_t* arg) {
        const T m = load(min);
        store(min, _mm256_min_epu8(s, m));
        store(arg, select(lt(m, s), load(arg), index));
    }
    static T set_where_less(T acc, T a, T b, T bits) { return or_(acc, and_(lt(a, b), bits)); }
    static bool any_lt(T a, T b) { return _mm256_movemask_epi8(lt(a, b)) != 0; }
};

}  // namespace sgg::detail::avx2
