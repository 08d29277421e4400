#include "render/raster.hpp"

#include <immintrin.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "core/parallel.hpp"

namespace sgg::detail {

namespace {

constexpr int kSubpixelBits = 8;
constexpr double kSubpixel = double(1 << kSubpixelBits);
constexpr int kBandRows = 16;  // rows per parallel task

// A convex polygon in view-relative coordinates, clipped one plane at a time.
using Polygon = std::vector<Vec3d>;

// Keeps the part of `poly` where plane.dot(p) >= 0.
void clip(Polygon& poly, const Eigen::Vector4d& plane, Polygon& scratch) {
    scratch.clear();
    const size_t n = poly.size();
    for (size_t i = 0; i < n; ++i) {
        const Vec3d& p = poly[i];
        const Vec3d& q = poly[(i + 1) % n];
        const double dp = plane.head<3>().dot(p) + plane[3], dq = plane.head<3>().dot(q) + plane[3];
        if (dp >= 0) scratch.push_back(p);
        if ((dp >= 0) != (dq >= 0)) scratch.push_back(p + (dp / (dp - dq)) * (q - p));
    }
    poly.swap(scratch);
}

// One screen triangle ready to draw: snapped vertices (positive orientation), its bounding
// box in pixels, and the plane of inverse depth w(u, v) = A u + B v + C.
struct ScreenTriangle {
    std::array<int64_t, 3> x, y;
    int32_t x0, x1, y0, y1;  // inclusive pixel box, clamped to the image
    double A, B, C;
    uint32_t index;
};

// The fill rule for an edge from (dx, dy): of an edge and its reverse, exactly one owns
// the samples that lie on it.
bool owns_edge(int64_t dx, int64_t dy) { return dy < 0 || (dy == 0 && dx > 0); }

void setup(const SceneTriangles& tris, const RasterView& view, double offset_x, double offset_y,
           std::vector<ScreenTriangle>& out) {
    out.clear();
    // The guard band: clipping to it keeps snapped coordinates, and so the edge functions'
    // products, far inside 64 bits.
    const double guard = 2.0 * double(std::max(view.width, view.height)) + 16.0;
    const double u_lo = -guard, u_hi = double(view.width) + guard;
    const double v_lo = -guard, v_hi = double(view.height) + guard;
    // Planes through the centre: u >= u_lo  <=>  fx x + (cx - u_lo) z >= 0, and so on.
    const Eigen::Vector4d planes[5] = {
        {0, 0, 1, -kRasterNear},
        {view.fx, 0, view.cx - u_lo, 0},
        {-view.fx, 0, u_hi - view.cx, 0},
        {0, view.fy, view.cy - v_lo, 0},
        {0, -view.fy, v_hi - view.cy, 0},
    };
    Polygon poly, scratch;
    for (size_t i = 0; i < tris.size(); ++i) {
        const Vec3d a = tris.a[i] - view.origin, b = tris.b[i] - view.origin, c = tris.c[i] - view.origin;
        // Inverse depth on the plane n.q = k through the ray q = z d(u, v): w = n.d / k.
        const Vec3d n = (b - a).cross(c - a);
        const double k = n.dot(a);
        if (!(k != 0.0) || !std::isfinite(k)) continue;  // seen edge-on (or degenerate)
        poly.assign({a, b, c});
        for (const auto& plane : planes) {
            clip(poly, plane, scratch);
            if (poly.size() < 3) break;
        }
        if (poly.size() < 3) continue;
        std::vector<std::array<int64_t, 2>> snapped(poly.size());
        for (size_t j = 0; j < poly.size(); ++j) {
            const double u = view.fx * poly[j].x() / poly[j].z() + view.cx - offset_x;
            const double v = view.fy * poly[j].y() / poly[j].z() + view.cy - offset_y;
            snapped[j] = {std::llround(u * kSubpixel), std::llround(v * kSubpixel)};
        }
        ScreenTriangle st;
        st.A = n.x() / (view.fx * k);
        st.B = n.y() / (view.fy * k);
        st.C = (n.z() - n.x() * view.cx / view.fx - n.y() * view.cy / view.fy) / k;
        st.index = uint32_t(i);
        for (size_t j = 1; j + 1 < snapped.size(); ++j) {  // the clipped polygon as a fan
            std::array<std::array<int64_t, 2>, 3> v = {snapped[0], snapped[j], snapped[j + 1]};
            const int64_t area = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[1][1] - v[0][1]) * (v[2][0] - v[0][0]);
            if (area == 0) continue;
            if (area < 0) std::swap(v[1], v[2]);
            int64_t xmin = v[0][0], xmax = v[0][0], ymin = v[0][1], ymax = v[0][1];
            for (int m = 0; m < 3; ++m) {
                st.x[m] = v[m][0];
                st.y[m] = v[m][1];
                xmin = std::min(xmin, v[m][0]);
                xmax = std::max(xmax, v[m][0]);
                ymin = std::min(ymin, v[m][1]);
                ymax = std::max(ymax, v[m][1]);
            }
            // Samples sit at integer pixel coordinates (the offset is in the vertices).
            const auto lo = [](int64_t s) { return int32_t((s + (1 << kSubpixelBits) - 1) >> kSubpixelBits); };
            const auto hi = [](int64_t s) { return int32_t(s >> kSubpixelBits); };
            st.x0 = std::max(0, lo(xmin));
            st.x1 = std::min(view.width - 1, hi(xmax));
            st.y0 = std::max(0, lo(ymin));
            st.y1 = std::min(view.height - 1, hi(ymax));
            if (st.x0 > st.x1 || st.y0 > st.y1) continue;
            out.push_back(st);
        }
    }
}

#pragma GCC push_options
#pragma GCC target("avx2")
// draw's pixel loop over x = x, x + 1, ... four at a time while four fit before x_last, with
// e the edge functions at x (advanced to where it stops; returns that x): the same integer
// edge tests, the same w = (A (x + offset_x) + B v) + C and the same depth test per pixel.
int32_t draw_span_avx2(const ScreenTriangle& t, int32_t x, int32_t x_last, int64_t (&e)[3], const int64_t (&dx_step)[3],
                       double b_v, double offset_x, double* inv_depth, uint32_t* triangle) {
    if (x + 3 > x_last) return x;
    __m256i edge[3], advance[3];
    for (int m = 0; m < 3; ++m) {
        edge[m] = _mm256_sub_epi64(_mm256_set1_epi64x(e[m]),
                                   _mm256_setr_epi64x(0, dx_step[m], 2 * dx_step[m], 3 * dx_step[m]));
        advance[m] = _mm256_set1_epi64x(4 * dx_step[m]);
    }
    const __m256d a = _mm256_set1_pd(t.A), bv = _mm256_set1_pd(b_v), c = _mm256_set1_pd(t.C),
                  ox = _mm256_set1_pd(offset_x);
    const __m128i sign = _mm_set1_epi32(int(0x80000000u)), index = _mm_xor_si128(_mm_set1_epi32(int(t.index)), sign);
    const __m128i lanes = _mm_setr_epi32(0, 1, 2, 3);
    const __m256i zero = _mm256_setzero_si256(), low_halves = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    const int32_t begin = x;
    for (; x + 3 <= x_last; x += 4) {
        const __m256i any = _mm256_or_si256(_mm256_or_si256(edge[0], edge[1]), edge[2]);
        const __m256i inside = _mm256_xor_si256(_mm256_cmpgt_epi64(zero, any), _mm256_set1_epi64x(-1));  // E >= 0
        if (!_mm256_testz_si256(inside, inside)) {
            const __m256d xs = _mm256_add_pd(_mm256_cvtepi32_pd(_mm_add_epi32(_mm_set1_epi32(x), lanes)), ox);
            const __m256d w = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(a, xs), bv), c);
            const __m256d old = _mm256_loadu_pd(inv_depth + x);
            const __m128i old_triangle = _mm_loadu_si128(reinterpret_cast<const __m128i*>(triangle + x));
            // t.index < old triangle, unsigned: compare with the sign bits flipped.
            const __m128i lower = _mm_cmpgt_epi32(_mm_xor_si128(old_triangle, sign), index);
            const __m256i lower64 = _mm256_cvtepi32_epi64(lower);
            const __m256d nearer = _mm256_or_pd(
                _mm256_cmp_pd(w, old, _CMP_GT_OQ),
                _mm256_and_pd(_mm256_cmp_pd(w, old, _CMP_EQ_OQ), _mm256_castsi256_pd(lower64)));
            const __m256i win = _mm256_and_si256(inside, _mm256_castpd_si256(nearer));
            _mm256_storeu_pd(inv_depth + x, _mm256_blendv_pd(old, w, _mm256_castsi256_pd(win)));
            const __m128i win32 = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(win, low_halves));
            _mm_storeu_si128(reinterpret_cast<__m128i*>(triangle + x),
                             _mm_blendv_epi8(old_triangle, _mm_set1_epi32(int(t.index)), win32));
        }
        for (int m = 0; m < 3; ++m) edge[m] = _mm256_sub_epi64(edge[m], advance[m]);
    }
    for (int m = 0; m < 3; ++m) e[m] -= int64_t(x - begin) * dx_step[m];
    return x;
}
#pragma GCC pop_options

// floor(a / b) and ceil(a / b) for b > 0 (C++ division truncates towards zero).
int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
int64_t ceil_div(int64_t a, int64_t b) { return a >= 0 ? (a + b - 1) / b : -(-a / b); }

void draw(const ScreenTriangle& t, int32_t row_begin, int32_t row_end, double offset_x, double offset_y,
          VisibilityBuffer& out, ShadeIsa isa) {
    const int32_t y0 = std::max(t.y0, row_begin), y1 = std::min(t.y1, row_end - 1);
    if (y0 > y1) return;
    // Edge m runs from vertex m to vertex m + 1; E_m(s) >= 0 inside (positive orientation).
    int64_t dx[3], dy[3], bias[3];
    for (int m = 0; m < 3; ++m) {
        const int n = (m + 1) % 3;
        dx[m] = t.x[n] - t.x[m];
        dy[m] = t.y[n] - t.y[m];
        bias[m] = owns_edge(dx[m], dy[m]) ? 0 : -1;  // E > 0, or E == 0 on an owned edge
    }
    const int64_t step = int64_t(1) << kSubpixelBits;
    const int64_t dx_step[3] = {dy[0] * step, dy[1] * step, dy[2] * step};  // E's change per pixel in x
    for (int32_t y = y0; y <= y1; ++y) {
        const int64_t sy = int64_t(y) * step;
        const int64_t sx0 = int64_t(t.x0) * step;
        int64_t e[3];
        for (int m = 0; m < 3; ++m) e[m] = dx[m] * (sy - t.y[m]) - dy[m] * (sx0 - t.x[m]) + bias[m];
        // The row's samples inside all three edges, x0 + k for k_lo <= k <= k_hi, solved from
        // E_m(x0 + k) = e_m - k dx_step_m >= 0: only those are visited (the bounding box of
        // a large triangle is mostly outside it). The tests below stay, so the span only
        // needs to hold every inside sample.
        int64_t k_lo = 0, k_hi = int64_t(t.x1 - t.x0);
        for (int m = 0; m < 3; ++m) {
            if (dx_step[m] > 0) k_hi = std::min(k_hi, floor_div(e[m], dx_step[m]));
            else if (dx_step[m] < 0) k_lo = std::max(k_lo, ceil_div(-e[m], -dx_step[m]));
            else if (e[m] < 0) k_hi = -1;  // an edge along the row, with the row outside it
        }
        if (k_lo > k_hi) continue;
        for (int m = 0; m < 3; ++m) e[m] -= k_lo * dx_step[m];
        const int32_t x_last = t.x0 + int32_t(k_hi);
        const double v = double(y) + offset_y;
        const size_t row = size_t(y) * size_t(out.width);
        int32_t x = t.x0 + int32_t(k_lo);
        if (isa != ShadeIsa::kScalar)  // the AVX2 spans on AVX-512 too
            x = draw_span_avx2(t, x, x_last, e, dx_step, t.B * v, offset_x, out.inv_depth.data() + row,
                               out.triangle.data() + row);
        for (; x <= x_last; ++x) {
            if ((e[0] | e[1] | e[2]) >= 0) {
                const double w = t.A * (double(x) + offset_x) + t.B * v + t.C;
                const size_t idx = row + size_t(x);
                if (w > out.inv_depth[idx] || (w == out.inv_depth[idx] && t.index < out.triangle[idx])) {
                    out.inv_depth[idx] = w;
                    out.triangle[idx] = t.index;
                }
            }
            for (int m = 0; m < 3; ++m) e[m] -= dx_step[m];
        }
    }
}

}  // namespace

void SceneTriangles::add_mesh(const Mesh& mesh, uint32_t geometry_id) {
    for (const auto& t : mesh.triangles) {
        a.push_back(mesh.vertices[size_t(t[0])].cast<double>());
        b.push_back(mesh.vertices[size_t(t[1])].cast<double>());
        c.push_back(mesh.vertices[size_t(t[2])].cast<double>());
        normal.push_back((b.back() - a.back()).cross(c.back() - a.back()));
        geometry.push_back(geometry_id);
    }
}

void rasterize(const SceneTriangles& triangles, const RasterView& view, double offset_x, double offset_y,
               int threads, VisibilityBuffer& out, ShadeIsa isa) {
    out.width = view.width;
    out.height = view.height;
    const size_t n = size_t(view.width) * size_t(view.height);
    out.triangle.assign(n, kNoTriangle);
    out.inv_depth.assign(n, 0.0);
    std::vector<ScreenTriangle> screen;
    setup(triangles, view, offset_x, offset_y, screen);
    const int bands = (view.height + kBandRows - 1) / kBandRows;
    parallel_for(bands, threads, [&](int band) {
        const int32_t begin = band * kBandRows, end = std::min(view.height, begin + kBandRows);
        for (const ScreenTriangle& t : screen) draw(t, begin, end, offset_x, offset_y, out, isa);
    });
}

}  // namespace sgg::detail
