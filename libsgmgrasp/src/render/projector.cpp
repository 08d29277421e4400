#include "render/projector.hpp"

#include <cmath>

#include "core/rng.hpp"

namespace sgg::detail {

Projector::Projector(uint64_t pattern_seed, double fill, double dot_px, const Vec3d& position,
                     double camera_fx, int camera_width, int camera_height, double power)
    : position_(position.cast<float>()), power_(power) {
    focal_ = float(camera_fx / dot_px);
    // 30 % margin so the projector covers the camera's field of view from its offset position.
    width_ = int(std::ceil(1.3 * camera_width / dot_px)) + 2;
    height_ = int(std::ceil(1.3 * camera_height / dot_px)) + 2;
    cx_ = 0.5f * float(width_ - 1);
    cy_ = 0.5f * float(height_ - 1);
    const size_t count = size_t(width_) * size_t(height_);
    dots_.assign(count + kDotsPadding, 0);
    Rng rng(pattern_seed);
    for (size_t i = 0; i < count; ++i) dots_[i] = rng.bernoulli(fill) ? 1 : 0;
}

float Projector::pattern_at(const Vec3f& p) const {
    const Vec3f q = p - position_;
    if (q.z() <= kNearZ) return 0.0f;
    const float u = focal_ * q.x() / q.z() + cx_;
    const float v = focal_ * q.y() / q.z() + cy_;
    if (!(u >= 0 && v >= 0 && u < float(width_ - 1) && v < float(height_ - 1))) return 0.0f;
    // Bilinear between dot centres: slightly blurred dots, as a real projector's optics give.
    const int iu = int(u), iv = int(v);
    const float tu = u - float(iu), tv = v - float(iv);
    const uint8_t* row0 = &dots_[size_t(iv) * size_t(width_) + size_t(iu)];
    const uint8_t* row1 = row0 + width_;
    return (float(row0[0]) * (1 - tu) + float(row0[1]) * tu) * (1 - tv) +
           (float(row1[0]) * (1 - tu) + float(row1[1]) * tu) * tv;
}

float Projector::lit_fraction() const {
    const size_t count = size_t(width_) * size_t(height_);
    size_t lit = 0;
    for (size_t i = 0; i < count; ++i) lit += dots_[i];
    return float(lit) / float(count);
}

}  // namespace sgg::detail
