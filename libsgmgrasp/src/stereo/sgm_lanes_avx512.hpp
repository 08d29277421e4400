// AVX-512 vector traits: 64 lanes of uint8 in a __m512i (F + BW, with VBMI for the
// whole-vector byte shifts and BITALG for the byte popcount). Included by
// sgm_isa_avx512.cpp only, inside its `#pragma GCC target(...)` region. The operations
// are those listed in sgm_lanes_portable.hpp.
#pragma once

#include <immintrin.h>

#include <cstdint>

#include "stereo/sgm_lanes_hmin.hpp"

namespace sgg::detail::avx512 {

struct V {
    static constexpr int kLanes = 64;
    static constexpr bool kNibbleTables = false;  // BITALG's byte popcount is one instruction
    using T = __m512i;
    using U = __m512i;
    static T load(const uint8_t* p) { return _mm512_loadu_si512(p); }
    static void store(uint8_t* p, T t) { _mm512_storeu_si512(p, t); }
    static T set1(uint8_t v) { return _mm512_set1_epi8(char(v)); }
    static T adds(T a, T b) { return _mm512_adds_epu8(a, b); }
    static T subs(T a, T b) { return _mm512_subs_epu8(a, b); }
    static T min(T a, T b) { return _mm512_min_epu8(a, b); }
    static T or_(T a, T b) { return _mm512_or_si512(a, b); }
    static T add(T a, T b) { return _mm512_add_epi8(a, b); }
    static T max(T a, T b) { return _mm512_max_epu8(a, b); }
    static T xor_(T a, T b) { return _mm512_xor_si512(a, b); }
    static T popcount(T a) { return _mm512_popcnt_epi8(a); }  // BITALG
    static T scale_q4(T a, U weight) {  // unpack and packus work per 128-bit lane: order kept
        const __m512i zero = _mm512_setzero_si512();
        const __m512i lo = _mm512_srli_epi16(_mm512_mullo_epi16(_mm512_unpacklo_epi8(a, zero), weight), 4);
        const __m512i hi = _mm512_srli_epi16(_mm512_mullo_epi16(_mm512_unpackhi_epi8(a, zero), weight), 4);
        return _mm512_packus_epi16(lo, hi);
    }
    static T reverse(T a) {  // bytes within each 128-bit lane, then the four lanes
        const __m512i within = _mm512_set4_epi32(0x00010203, 0x04050607, 0x08090A0B, 0x0C0D0E0F);
        return _mm512_shuffle_i64x2(_mm512_shuffle_epi8(a, within), _mm512_shuffle_epi8(a, within),
                                    0x1B);
    }
    // Byte shifts across the whole vector: one two-source byte permute (VBMI) each.
    static T shift_in_low(T prev, T a) {  // index 127: byte 63 of prev, j - 1: byte j - 1 of a
        const __m512i index = _mm512_set_epi8(
            62, 61, 60, 59, 58, 57, 56, 55, 54, 53, 52, 51, 50, 49, 48, 47, 46, 45, 44, 43, 42,
            41, 40, 39, 38, 37, 36, 35, 34, 33, 32, 31, 30, 29, 28, 27, 26, 25, 24, 23, 22, 21,
            20, 19, 18, 17, 16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 127);
        return _mm512_permutex2var_epi8(a, index, prev);
    }
    static T shift_in_high(T a, T next) {  // j + 1: byte j + 1 of a, index 64: byte 0 of next
        const __m512i index = _mm512_set_epi8(
            64, 63, 62, 61, 60, 59, 58, 57, 56, 55, 54, 53, 52, 51, 50, 49, 48, 47, 46, 45, 44,
            43, 42, 41, 40, 39, 38, 37, 36, 35, 34, 33, 32, 31, 30, 29, 28, 27, 26, 25, 24, 23,
            22, 21, 20, 19, 18, 17, 16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1);
        return _mm512_permutex2var_epi8(a, index, next);
    }
    static uint8_t hmin(T a) {
        return uint8_t(x86::horizontal_min_u8(
            _mm256_min_epu8(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1))));
    }
    static T hmin_splat(T a) {
        return _mm512_broadcastb_epi8(x86::horizontal_min_u8_lane0(
            _mm256_min_epu8(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1))));
    }
    // Four reductions in one: pair the 256-bit halves of a|b and c|d, then the 128-bit
    // lanes, so that lane j of m holds the 16 partial minima of input j; then within the
    // lanes (byte 0 ends up the minimum; the zeros shifted in never reach it).
    static void hmin4(T a, T b, T c, T d, T* out) {
        const __m512i ab = _mm512_min_epu8(_mm512_shuffle_i64x2(a, b, 0x44), _mm512_shuffle_i64x2(a, b, 0xEE));
        const __m512i cd = _mm512_min_epu8(_mm512_shuffle_i64x2(c, d, 0x44), _mm512_shuffle_i64x2(c, d, 0xEE));
        __m512i m = _mm512_min_epu8(_mm512_shuffle_i64x2(ab, cd, 0x88), _mm512_shuffle_i64x2(ab, cd, 0xDD));
        m = _mm512_min_epu8(m, _mm512_bsrli_epi128(m, 8));
        m = _mm512_min_epu8(m, _mm512_srli_epi64(m, 32));
        m = _mm512_min_epu8(m, _mm512_srli_epi32(m, 16));
        m = _mm512_min_epu8(m, _mm512_srli_epi16(m, 8));
        const __m512i splat = _mm512_shuffle_epi8(m, _mm512_setzero_si512());
        out[0] = _mm512_shuffle_i64x2(splat, splat, 0x00);
        out[1] = _mm512_shuffle_i64x2(splat, splat, 0x55);
        out[2] = _mm512_shuffle_i64x2(splat, splat, 0xAA);
        out[3] = _mm512_shuffle_i64x2(splat, splat, 0xFF);
    }
    static void widen(T a, U& lo, U& hi) {
        lo = _mm512_cvtepu8_epi16(_mm512_castsi512_si256(a));
        hi = _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(a, 1));
    }
    static U add16(U a, U b) { return _mm512_add_epi16(a, b); }
    static U load16(const uint16_t* p) { return _mm512_loadu_si512(p); }
    static void store16(uint16_t* p, U u) { _mm512_storeu_si512(p, u); }
    static U set1_16(uint16_t v) { return _mm512_set1_epi16(int16_t(v)); }
    static U min16(U a, U b) { return _mm512_min_epu16(a, b); }
    static U or16(U a, U b) { return _mm512_or_si512(a, b); }
    static uint16_t hmin16(U a) {
        return x86::horizontal_min_u16(_mm256_min_epu16(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1)));
    }
    static int first_eq16(U a, uint16_t value) {
        const uint32_t m = _mm512_cmpeq_epi16_mask(a, set1_16(value));
        return m ? __builtin_ctz(m) : -1;
    }
    static void keep_lower_or_equal16(U s, U index, uint16_t* min, uint16_t* arg) {
        const __mmask32 lower = _mm512_cmple_epu16_mask(s, load16(min));
        _mm512_mask_storeu_epi16(min, lower, s);
        _mm512_mask_storeu_epi16(arg, lower, index);
    }
    static void stream16(uint16_t* p, U u) { _mm512_stream_si512((__m512i*)p, u); }
    static void fence() { _mm_sfence(); }
    static int first_eq(T a, uint8_t value) {
        const uint64_t m = _mm512_cmpeq_epi8_mask(a, set1(value));
        return m ? __builtin_ctzll(m) : -1;
    }
    static void keep_lower_or_equal(T s, T index, uint8_t* min, uint8_t* arg) {
        const __mmask64 lower = _mm512_cmple_epu8_mask(s, load(min));
        _mm512_mask_storeu_epi8(min, lower, s);
        _mm512_mask_storeu_epi8(arg, lower, index);
    }
    static T set_where_less(T acc, T a, T b, T bits) {
        return _mm512_mask_add_epi8(acc, _mm512_cmplt_epu8_mask(a, b), acc, bits);  // add = or here
    }
    static bool any_lt(T a, T b) { return _mm512_cmplt_epu8_mask(a, b) != 0; }
};

}  // namespace sgg::detail::avx512
