// Step 3 of the annotation (paper, section III-C): do the open fingers of a grasp reach
// their contacts from above without touching anything? Each finger's volume (finger_thickness
// along the closing direction from `clearance` outside its contact, finger_width across),
// swept from above the scene down to the contact's height, is tested exactly against every
// object's triangles and with a grid of vertical rays against the support and the bin.
#pragma once

#include <cstdint>
#include <vector>

#include "annotate/annotate.hpp"
#include "core/mesh.hpp"

namespace sgg::detail {

// One object's triangles as flat arrays with their x-y bounds, bucketed in a uniform x-y grid,
// for the exact finger test.
struct TriangleSoup {
    Eigen::AlignedBox3f bounds;
    std::vector<Vec3f> corners;               // 3 per triangle
    std::vector<Eigen::Vector4f> xy_bounds;   // min x, min y, max x, max y per triangle
    // The grid: cell (ix, iy) lists the triangles whose x-y bounds meet it (CSR arrays).
    Eigen::Vector2f origin = Eigen::Vector2f::Zero();
    float cell = 1.0f;
    int nx = 1, ny = 1;
    std::vector<uint32_t> cell_start, cell_items;

    explicit TriangleSoup(const Mesh& mesh);
    int cell_x(float x) const { return std::clamp(int(std::floor((x - origin.x()) / cell)), 0, nx - 1); }
    int cell_y(float y) const { return std::clamp(int(std::floor((y - origin.y()) / cell)), 0, ny - 1); }
};

constexpr int32_t kNoBlocker = -1;

class FingerTest {
public:
    FingerTest(const AnnotateInput& in, const AnnotateParams& p);

    // True if the finger at `contact`, closing against `outward` (unit, horizontal), with its
    // inner face `clearance` outside the contact, meets nothing on its way down.
    bool clear(const Vec3f& contact, const Vec3f& outward, float clearance) const {
        return object_in_finger(contact, outward, clearance) < 0 && !rays_blocked(contact, outward, clearance);
    }
    // The same test, naming what is in the way: kNoBlocker when clear() is true, else the
    // instance of an object reaching into the finger (the exact test) or of the first
    // surface a ray meets (an object, kBinInstance, kSupportInstance).
    int32_t blocker(const Vec3f& contact, const Vec3f& outward, float clearance) const;

private:
    // Whether one of the finger's vertical rays meets a surface; with `hit`, the instance of
    // the first surface one meets (a nearest-hit query instead of the any-hit one).
    bool rays_blocked(const Vec3f& contact, const Vec3f& outward, float clearance, int32_t* hit = nullptr) const;
    // The index into in.objects of an object reaching into the finger, or -1.
    int object_in_finger(const Vec3f& contact, const Vec3f& outward, float clearance) const;

    const AnnotateInput& in_;
    const AnnotateParams& p_;
    float ray_start_z_;
    std::vector<TriangleSoup> soups_;
};

// Step 3 for any rectangle in the left image (a network's prediction, or a label): the fingers'
// inner faces at the rectangle's two ends (centre +- opening / 2 along `angle`, GG-CNN's
// convention, pixels), back-projected at camera depth `depth` (metres), each descending from
// above the scene to that depth. kNoBlocker when both fingers are clear, else what the first
// one meets (FingerTest::blocker).
int32_t rectangle_blocker(const AnnotateInput& in, const AnnotateParams& p, float center_x, float center_y,
                          float angle, float opening, float depth);

}  // namespace sgg::detail
