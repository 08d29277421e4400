#include "stereo/register_depth.hpp"

#include <algorithm>
#include <cmath>

namespace sgg::detail {

void register_depth(const Intrinsics& from, const float* depth, const Intrinsics& to, const Vec3d& position,
                    float* out) {
    const size_t to_width = size_t(to.width), to_height = size_t(to.height);
    std::fill_n(out, to_width * to_height, 0.0f);
    // The colour pixels whose centres lie in [lo, hi): ceil(lo) .. ceil(hi) - 1, clipped to
    // the image.
    const auto covered = [](double lo, double hi, int32_t size, int32_t& first, int32_t& last) {
        const double a = std::max(std::ceil(lo), 0.0), b = std::min(std::ceil(hi) - 1.0, double(size - 1));
        if (!(a <= b)) return false;
        first = int32_t(a);
        last = int32_t(b);
        return true;
    };
    for (int32_t v = 0; v < from.height; ++v)
        for (int32_t u = 0; u < from.width; ++u) {
            const float z = depth[size_t(v) * size_t(from.width) + size_t(u)];
            if (!(z > 0)) continue;
            const double zc = double(z) - position.z();  // depth in the colour camera
            if (!(zc > 0)) continue;
            // The footprint's corners in the left frame, then seen from the colour camera.
            const Vec3d lo = from.unproject(double(u) - 0.5, double(v) - 0.5, double(z)) - position;
            const Vec3d hi = from.unproject(double(u) + 0.5, double(v) + 0.5, double(z)) - position;
            const double u_lo = to.fx * lo.x() / zc + to.cx, u_hi = to.fx * hi.x() / zc + to.cx;
            const double v_lo = to.fy * lo.y() / zc + to.cy, v_hi = to.fy * hi.y() / zc + to.cy;
            int32_t x0, x1, y0, y1;
            if (!covered(u_lo, u_hi, to.width, x0, x1) || !covered(v_lo, v_hi, to.height, y0, y1)) continue;
            const float value = float(zc);
            for (int32_t y = y0; y <= y1; ++y) {
                float* row = out + size_t(y) * to_width;
                for (int32_t x = x0; x <= x1; ++x) row[x] = row[x] > 0 ? std::min(row[x], value) : value;
            }
        }
}

}  // namespace sgg::detail
