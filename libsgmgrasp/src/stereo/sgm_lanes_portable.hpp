// Portable vector traits: plain C++ on 16-lane arrays, which the compiler vectorises
// for the library's baseline instruction set. Included by sgm_isa_portable.cpp only.
// The vector-traits type V that the SGM kernels (sgm_*_kernel.hpp) are written against.
// V provides: kLanes (uint8 lanes per vector), T (vector of uint8), U (vector of
// kLanes / 2 uint16), load/store (unaligned), set1, add (wrapping u8), adds/subs
// (saturating u8), min, max, or_, xor_, popcount (per byte), scale_q4(a, w) =
// min(255, (a · w) >> 4) per lane (w = set1_16(q), q <= 64), shift_in_low(prev, a) =
// {prev[last], a[0..last-1]}, shift_in_high(a, next) = {a[1..last], next[0]}, hmin
// (horizontal min), hmin_splat (every lane = the horizontal min), hmin4 (hmin_splat of
// four vectors at once), widen (u8 -> two U, lane order kept), add16, load16, store16,
// stream16 (non-temporal store to 64-byte aligned memory), fence (orders the streaming
// stores), first_eq (index of the first lane equal to a value, -1 if none),
// keep_lower_or_equal(s, i, min, arg) (where s <= min[lane]: min[lane] = s, arg[lane] =
// i), set_where_less(acc, a, b, bits) = acc | (a < b ? bits : 0) (bits not yet set in
// acc), any_lt(a, b) (some lane of a below b's) and reverse (lane order reversed); on U:
// set1_16, min16, or16, hmin16, first_eq16 and keep_lower_or_equal16, the 16-bit
// counterparts. Comparisons are unsigned. kNibbleTables says whether the cost kernel
// looks its popcounts up by nibbles; where it does (AVX2), V also has low_nibbles,
// high_nibbles, table16 (a 16-byte table in every 16-lane block) and lookup16.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>

namespace sgg::detail::portable {

struct V {
    static constexpr int kLanes = 16;
    static constexpr bool kNibbleTables = false;
    struct T { uint8_t b[16]; };
    struct U { uint16_t h[8]; };
    static T load(const uint8_t* p) { T t; std::memcpy(t.b, p, 16); return t; }
    static void store(uint8_t* p, T t) { std::memcpy(p, t.b, 16); }
    static T set1(uint8_t v) { T t; for (auto& b : t.b) b = v; return t; }
    static T adds(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = uint8_t(std::min(255, a.b[i] + b.b[i]));
        return a;
    }
    static T subs(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = uint8_t(std::max(0, a.b[i] - b.b[i]));
        return a;
    }
    static T min(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = std::min(a.b[i], b.b[i]);
        return a;
    }
    static T or_(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] |= b.b[i];
        return a;
    }
    static T add(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = uint8_t(a.b[i] + b.b[i]);
        return a;
    }
    static T max(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = std::max(a.b[i], b.b[i]);
        return a;
    }
    static T xor_(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] ^= b.b[i];
        return a;
    }
    static T popcount(T a) {
        for (auto& b : a.b) b = uint8_t(__builtin_popcount(b));
        return a;
    }
    static T scale_q4(T a, U weight) {
        for (auto& b : a.b) b = uint8_t(std::min(255, (b * weight.h[0]) >> 4));
        return a;
    }
    static T and_(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] &= b.b[i];
        return a;
    }
    static T reverse(T a) {
        std::reverse(a.b, a.b + 16);
        return a;
    }
    static T shift_in_low(T prev, T a) {
        T t;
        t.b[0] = prev.b[15];
        for (int i = 1; i < 16; ++i) t.b[i] = a.b[i - 1];
        return t;
    }
    static T shift_in_high(T a, T next) {
        T t;
        for (int i = 0; i < 15; ++i) t.b[i] = a.b[i + 1];
        t.b[15] = next.b[0];
        return t;
    }
    static uint8_t hmin(T a) { return *std::min_element(a.b, a.b + 16); }
    static T hmin_splat(T a) { return set1(hmin(a)); }
    static void hmin4(T a, T b, T c, T d, T* out) {
        out[0] = hmin_splat(a), out[1] = hmin_splat(b), out[2] = hmin_splat(c), out[3] = hmin_splat(d);
    }
    static void widen(T a, U& lo, U& hi) {
        for (int i = 0; i < 8; ++i) lo.h[i] = a.b[i], hi.h[i] = a.b[i + 8];
    }
    static U add16(U a, U b) {
        for (int i = 0; i < 8; ++i) a.h[i] = uint16_t(a.h[i] + b.h[i]);
        return a;
    }
    static U load16(const uint16_t* p) { U u; std::memcpy(u.h, p, 16); return u; }
    static void store16(uint16_t* p, U u) { std::memcpy(p, u.h, 16); }
    static U set1_16(uint16_t v) { U u; for (auto& h : u.h) h = v; return u; }
    static U min16(U a, U b) {
        for (int i = 0; i < 8; ++i) a.h[i] = std::min(a.h[i], b.h[i]);
        return a;
    }
    static U or16(U a, U b) {
        for (int i = 0; i < 8; ++i) a.h[i] |= b.h[i];
        return a;
    }
    static uint16_t hmin16(U a) { return *std::min_element(a.h, a.h + 8); }
    static int first_eq16(U a, uint16_t value) {
        for (int i = 0; i < 8; ++i)
            if (a.h[i] == value) return i;
        return -1;
    }
    static void keep_lower_or_equal16(U s, U index, uint16_t* min, uint16_t* arg) {
        for (int i = 0; i < 8; ++i)
            if (s.h[i] <= min[i]) min[i] = s.h[i], arg[i] = index.h[i];
    }
    static void stream16(uint16_t* p, U u) { store16(p, u); }
    static void fence() {}
    static int first_eq(T a, uint8_t value) {
        for (int i = 0; i < 16; ++i)
            if (a.b[i] == value) return i;
        return -1;
    }
    static T lt(T a, T b) {
        for (int i = 0; i < 16; ++i) a.b[i] = a.b[i] < b.b[i] ? 0xFF : 0;
        return a;
    }
    static void keep_lower_or_equal(T s, T index, uint8_t* min, uint8_t* arg) {
        for (int i = 0; i < 16; ++i)
            if (s.b[i] <= min[i]) min[i] = s.b[i], arg[i] = index.b[i];
    }
    static T set_where_less(T acc, T a, T b, T bits) { return or_(acc, and_(lt(a, b), bits)); }
    static bool any_lt(T a, T b) {
        for (int i = 0; i < 16; ++i)
            if (a.b[i] < b.b[i]) return true;
        return false;
    }
};

}  // namespace sgg::detail::portable
