// The random-dot projector: a fixed binary dot pattern (like Roboception's
// rc_randomdot) projected from a point between the two cameras.
#pragma once

#include <cstdint>
#include <vector>

#include "mesh.hpp"

namespace sgg::detail {

class Projector {
public:
    // position: projector centre in the left camera frame (same orientation as the cameras).
    // fill: fraction of lit dots. dot_px: size of one dot in camera pixels (focal ratio).
    Projector(uint64_t pattern_seed, double fill, double dot_px, const Vec3d& position,
              double camera_fx, int camera_width, int camera_height, double power);

    // Pattern intensity in [0, 1] reaching the point p (left camera frame),
    // ignoring occlusion; 0 outside the projector's field of view.
    float pattern_at(const Vec3f& p) const;
    const Vec3f& position() const { return position_; }
    double power() const { return power_; }
    int pattern_width() const { return width_; }
    int pattern_height() const { return height_; }
    float lit_fraction() const;

private:
    Vec3f position_;
    float focal_, cx_, cy_;
    int width_, height_;
    double power_;
    std::vector<uint8_t> dots_;  // 1 = lit
};

}  // namespace sgg::detail
