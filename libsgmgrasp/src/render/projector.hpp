// The random-dot projector: a fixed binary dot pattern (like Roboception's
// rc_randomdot) projected from a point between the two cameras.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/mesh.hpp"

namespace sgg::detail {

// The projector's settings and their defaults (sgg_config's projector_* fields; its position
// defaults to the stereo pair's midpoint, from the sensor preset).
struct ProjectorParams {
    double power = 1.0;                 // irradiance of a lit dot at 0.5 m, relative
    double fill = 0.5;                  // fraction of the pattern that is lit
    double dot_px = 2.5;                // dot size in camera pixels at 0.5 m
    uint64_t pattern_seed = 0x5eed0f5eedull;  // fixed per device, like a real projector
};

class Projector {
public:
    // position: projector centre in the left camera frame (same orientation as the cameras).
    // fill: fraction of lit dots. dot_px: size of one dot in camera pixels (focal ratio).
    Projector(uint64_t pattern_seed, double fill, double dot_px, const Vec3d& position,
              double camera_fx, int camera_width, int camera_height, double power);

    // Pattern intensity in [0, 1] reaching the point p (left camera frame),
    // ignoring occlusion; 0 outside the projector's field of view and for points less than
    // kNearZ in front of it.
    static constexpr float kNearZ = 1e-6f;
    float pattern_at(const Vec3f& p) const;
    const Vec3f& position() const { return position_; }
    double power() const { return power_; }
    int pattern_width() const { return width_; }
    int pattern_height() const { return height_; }
    float lit_fraction() const;
    // What the vectorised pattern row (shade_rows.cpp) reads: the pattern's focal length and
    // centre in its own pixels, and its dots, row-major and followed by kDotsPadding zero
    // bytes, so that a 4-byte load at any dot stays inside the buffer.
    static constexpr size_t kDotsPadding = 4;
    float focal() const { return focal_; }
    float cx() const { return cx_; }
    float cy() const { return cy_; }
    const uint8_t* dots() const { return dots_.data(); }

private:
    Vec3f position_;
    float focal_, cx_, cy_;
    int width_, height_;
    double power_;
    std::vector<uint8_t> dots_;  // 1 = lit; kDotsPadding more at the end
};

}  // namespace sgg::detail
