#include "raster.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "parallel.hpp"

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

void draw(const ScreenTriangle& t, int32_t row_begin, int32_t row_end, double offset_x, double offset_y,
          VisibilityBuffer& out) {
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
    for (int32_t y = y0; y <= y1; ++y) {
        const int64_t sy = int64_t(y) * step;
        const int64_t sx0 = int64_t(t.x0) * step;
        int64_t e[3];
        for (int m = 0; m < 3; ++m) e[m] = dx[m] * (sy - t.y[m]) - dy[m] * (sx0 - t.x[m]) + bias[m];
        const double v = double(y) + offset_y;
        const size_t row = size_t(y) * size_t(out.width);
        for (int32_t x = t.x0; x <= t.x1; ++x) {
            if ((e[0] | e[1] | e[2]) >= 0) {
                const double w = t.A * (double(x) + offset_x) + t.B * v + t.C;
                const size_t idx = row + size_t(x);
                if (w > out.inv_depth[idx] || (w == out.inv_depth[idx] && t.index < out.triangle[idx])) {
                    out.inv_depth[idx] = w;
                    out.triangle[idx] = t.index;
                }
            }
            for (int m = 0; m < 3; ++m) e[m] -= dy[m] * step;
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
               int threads, VisibilityBuffer& out) {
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
        for (const ScreenTriangle& t : screen) draw(t, begin, end, offset_x, offset_y, out);
    });
}

}  // namespace sgg::detail
