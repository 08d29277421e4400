// Horizontal minima of 256-bit vectors, for the AVX2 and AVX-512 vector traits. Included
// inside the `#pragma GCC target` region of sgm_isa_avx2.cpp or sgm_isa_avx512.cpp, so
// these compile for that instruction set; internal linkage keeps the two copies apart.
#pragma once

#include <immintrin.h>

#include <cstdint>

namespace sgg::detail::x86 {
namespace {

// The minimum of the 32 bytes of v in the low 16-bit lane (so also in byte 0).
inline __m128i horizontal_min_u8_lane0(__m256i v) {
    __m128i m = _mm_min_epu8(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    m = _mm_min_epu8(m, _mm_srli_epi16(m, 8));
    return _mm_minpos_epu16(_mm_and_si128(m, _mm_set1_epi16(0xFF)));
}
inline int horizontal_min_u8(__m256i v) {
    return _mm_cvtsi128_si32(horizontal_min_u8_lane0(v)) & 0xFFFF;
}
inline uint16_t horizontal_min_u16(__m256i v) {
    const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    return uint16_t(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}

}  // namespace
}  // namespace sgg::detail::x86
