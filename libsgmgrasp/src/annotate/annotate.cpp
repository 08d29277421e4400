#include "annotate/annotate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include "annotate/annotate_contacts.hpp"
#include "annotate/annotate_fingers.hpp"
#include "core/error.hpp"
#include "core/rng.hpp"
#include "render/view_scene.hpp"
#include "sgmgrasp.h"

namespace sgg::detail {

namespace {

// The shape-derived maximum opening is this factor times the object's footprint width
// across its minor principal axis: wide enough for grasps oblique within the friction
// cone, narrow enough to forbid end-to-end grasps along a long object.
constexpr double kShapeOpeningSlack = 1.2;
// Rectangles tried per tile, in score order, before the tile is given up: bounds the
// ray casting when every good candidate of a tile is blocked.
constexpr int kMaxTriesPerTile = 32;

// Width of the object's footprint in the image plane (x, y) across its minor principal
// axis: the "dynamic" maximum opening of the paper.
double footprint_minor_width(const Mesh& mesh) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& v : mesh.vertices) mean += v.head<2>().cast<double>();
    mean /= double(mesh.vertices.size());
    Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
    for (const auto& v : mesh.vertices) {
        const Eigen::Vector2d d = v.head<2>().cast<double>() - mean;
        covariance += d * d.transpose();
    }
    // Closed form for the symmetric 2x2 case: the minor axis is the eigenvector of the
    // smaller eigenvalue, perpendicular to the major axis at angle theta.
    const double theta =
        0.5 * std::atan2(2 * covariance(0, 1), covariance(0, 0) - covariance(1, 1));
    const Eigen::Vector2d minor(-std::sin(theta), std::cos(theta));
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& v : mesh.vertices) {
        const double s = minor.dot(v.head<2>().cast<double>());
        lo = std::min(lo, s);
        hi = std::max(hi, s);
    }
    return hi - lo;
}

Vec3d centre_of_mass(const Mesh& mesh) {
    // An open or flat mesh has no enclosed volume; its bounding-box centre stands in.
    if (std::abs(mesh.signed_volume()) > 1e-12) return mesh.volume_centroid();
    return mesh.bounds().center().cast<double>();
}

// An antipodal pair that survived step 2, with what pruning needs.
struct PairCandidate {
    int32_t tile;
    float score;
    int32_t object;  // index into AnnotateInput::objects
    int32_t a, b;    // indices into that object's Contacts
    float antipodality;
    bool operator<(const PairCandidate& o) const {
        return std::tie(tile, score, object, a, b) < std::tie(o.tile, o.score, o.object, o.a, o.b);
    }
};

struct ObjectData {
    Contacts contacts;
    Eigen::Vector2d projected_com;
};

class Annotator {
public:
    Annotator(const AnnotateInput& in, const AnnotateParams& p) : in_(in), p_(p), fingers_(in, p) {}

    // Step 2: every antipodal pair of one object's candidates, scored and assigned a tile.
    void collect_pairs(int32_t object, const ObjectData& data, double max_opening,
                       std::vector<PairCandidate>& out) const {
        const Contacts& c = data.contacts;
        // At least the smallest positive float, so that min_opening = 0 still rejects a
        // degenerate pair of coincident contacts (no contact line, phi-bar undefined).
        const float min2 = std::max(p_.min_opening * p_.min_opening, std::numeric_limits<float>::min());
        const float max2 = float(max_opening * max_opening);
        const float cos_cone = float(std::cos(std::atan(double(p_.friction))));
        const float cos2_cone = cos_cone * cos_cone;
        const float sin_line = float(std::sin(p_.line_tolerance_deg * kDegToRad));
        const float sin2_line = sin_line * sin_line;
        const size_t n = c.size();
        for (size_t i = 0; i < n; ++i) {
            const float xi = c.px[i], yi = c.py[i], zi = c.pz[i];
            const float nxi = c.nx[i], nyi = c.ny[i], nzi = c.nz[i];
            for (size_t j = i + 1; j < n; ++j) {
                const float dx = c.px[j] - xi, dy = c.py[j] - yi, dz = c.pz[j] - zi;
                const float length2 = dx * dx + dy * dy + dz * dz;
                if (length2 < min2 || length2 > max2) continue;
                if (dz * dz > length2 * sin2_line) continue;
                // With d = p_j - p_i, the inward normal at i must point along d and the one at
                // j against it, each within the friction cone. The test is the same whichever
                // contact is called i, and it rejects surfaces facing each other (the inside of
                // a U), which an unsigned test would accept.
                const float ci = nxi * dx + nyi * dy + nzi * dz;
                const float cj = c.nx[j] * dx + c.ny[j] * dy + c.nz[j] * dz;
                if (ci > 0 || cj < 0) continue;
                const float need = length2 * cos2_cone;
                if (ci * ci < need || cj * cj < need) continue;
                const float length = std::sqrt(length2);
                const float phi = 0.5f * (std::acos(std::min(1.0f, -ci / length)) +
                                          std::acos(std::min(1.0f, cj / length)));
                // Computed exactly as make_grasp does, so the tile matches the final centre.
                const Vec3f mid = 0.5f * (c.point(i) + c.point(j));
                const Eigen::Vector2d centre = in_.intrinsics.project(mid.cast<double>());
                const int32_t tile = tile_of(centre);
                if (tile < 0) continue;
                const double distance = (centre - data.projected_com).norm();
                const float score = float(p_.weight_distance * distance + p_.weight_antipodality * phi);
                out.push_back({tile, score, object, int32_t(i), int32_t(j), phi});
            }
        }
    }

    // Step 4 geometry plus the step 3 and mask checks; false if the grasp is rejected.
    bool make_grasp(const PairCandidate& pc, const ObjectData& data, Grasp& g) const {
        const Vec3f a = data.contacts.point(pc.a), b = data.contacts.point(pc.b);
        const Intrinsics& k = in_.intrinsics;
        const Eigen::Vector2d ua = k.project(a.cast<double>()), ub = k.project(b.cast<double>());
        const Eigen::Vector2d centre = k.project((0.5f * (a + b)).cast<double>());
        const Eigen::Vector2d edge = ub - ua;
        const double projected = edge.norm();
        if (!(projected > 0)) return false;
        g.center_x = float(centre.x());
        g.center_y = float(centre.y());
        g.angle = grasp_angle(edge.x(), edge.y());
        // The fingers' inner faces: `clearance` outside each contact, the gap within the gripper.
        const float distance = (b - a).norm();
        const float clearance = finger_clearance(distance, p_);
        if (!(clearance >= 0)) return false;  // no room for the fingers
        g.opening = float(projected * (distance + 2 * clearance) / distance);
        g.jaw = p_.jaw_fraction * g.opening;
        g.antipodality = pc.antipodality;
        g.score = pc.score;
        g.object = in_.objects[pc.object].instance_id;
        for (int i = 0; i < 3; ++i) {
            g.contact_a[i] = a[i];
            g.contact_b[i] = b[i];
        }
        if (jaws_overlap_other_instance(g, centre, edge / projected, projected)) return false;
        // Fingers move along the horizontal part of the contact line.
        Vec3f axis(b.x() - a.x(), b.y() - a.y(), 0.0f);
        const float axis_length = axis.norm();
        if (!(axis_length > 0)) return false;
        axis /= axis_length;
        return fingers_.clear(a, -axis, clearance) && fingers_.clear(b, axis, clearance);
    }

private:
    // Pixel centres are at integer coordinates, so the image spans [-0.5, size - 0.5).
    int32_t tile_of(const Eigen::Vector2d& uv) const {
        const double u = uv.x() + 0.5, v = uv.y() + 0.5;
        const Intrinsics& k = in_.intrinsics;
        if (!(u >= 0 && u < k.width && v >= 0 && v < k.height)) return -1;
        const int32_t tx = std::min(p_.tiles_x - 1, int32_t(u * p_.tiles_x / k.width));
        const int32_t ty = std::min(p_.tiles_y - 1, int32_t(v * p_.tiles_y / k.height));
        return ty * p_.tiles_x + tx;
    }

    // The paper's mask pruning: the parts of the rectangle beyond each contact (where the
    // jaws are) must not cover another object's pixels, nor the bin's: a label whose jaw lies
    // on a wall would teach the network that such grasps are fine. Sampled every half pixel
    // so that no pixel the strip touches is skipped by the rounding.
    bool jaws_overlap_other_instance(const Grasp& g, const Eigen::Vector2d& centre,
                                   const Eigen::Vector2d& along, double projected) const {
        const Eigen::Vector2d across(-along.y(), along.x());
        const double inner = 0.5 * projected, outer = 0.5 * g.opening;
        const int steps_along = std::max(1, int(std::ceil(2 * (outer - inner))));
        const int steps_across = std::max(1, int(std::ceil(2 * g.jaw)));
        const Intrinsics& k = in_.intrinsics;
        for (int side = -1; side <= 1; side += 2)
            for (int i = 0; i <= steps_along; ++i) {
                const double s = inner + (outer - inner) * i / steps_along;
                // Only the samples that land in the image can hit the mask: the j range of
                // this row is clipped to them (with a margin of two samples against rounding,
                // the exact test below stays), so a rectangle far larger than the image (a
                // long focal length) costs its rows, not its area. Same samples, same result.
                int j_first = 0, j_last = steps_across;
                clip_to_image(centre + side * s * along, across, g.jaw, steps_across, j_first, j_last);
                for (int j = j_first; j <= j_last; ++j) {
                    const double t = g.jaw * (double(j) / steps_across - 0.5);
                    const Eigen::Vector2d uv = centre + side * s * along + t * across;
                    const long col = std::lround(uv.x()), row = std::lround(uv.y());
                    if (col < 0 || row < 0 || col >= k.width || row >= k.height) continue;
                    const uint8_t id = in_.mask[row * k.width + col];
                    if (id != kSupportInstance && id != g.object) return true;
                }
            }
        return false;
    }

    // The samples j in [0, steps] of the segment base + t_j * across, t_j = jaw * (j / steps
    // - 0.5), whose rounded pixel can be inside the image (-0.5 < x < width - 0.5, likewise
    // for y): narrows [first, last] to a superset of them, widened by 0.01 px (far above the
    // rounding of the sample positions) and one sample; first > last when there is none.
    void clip_to_image(const Eigen::Vector2d& base, const Eigen::Vector2d& across, double jaw,
                       int steps, int& first, int& last) const {
        const Intrinsics& k = in_.intrinsics;
        constexpr double kMargin = 0.01;
        double lo = 0, hi = steps;
        for (int axis = 0; axis < 2; ++axis) {
            const double limit = axis == 0 ? k.width : k.height;
            const double start = base[axis] - 0.5 * jaw * across[axis];  // at j = 0
            const double step = jaw * across[axis] / steps;               // per sample
            if (!(std::abs(step) * steps >= 1e-3)) {  // (nearly) constant along the segment
                if (!(start > -1.5 && start < limit + 0.5)) { first = 1; last = 0; return; }
                continue;
            }
            double a = (-0.5 - kMargin - start) / step, b = (limit - 0.5 + kMargin - start) / step;
            if (a > b) std::swap(a, b);
            lo = std::max(lo, a - 1);
            hi = std::min(hi, b + 1);
        }
        if (!(lo <= hi)) { first = 1; last = 0; return; }
        first = std::max(first, int(std::floor(lo)));
        last = std::min(last, int(std::ceil(hi)));
    }

    const AnnotateInput& in_;
    const AnnotateParams& p_;
    FingerTest fingers_;
};

void validate_input(const AnnotateInput& in) {
    if (!in.scene) throw Error(kNullPointer, "annotate: input scene is NULL");
    if (!in.mask) throw Error(kNullPointer, "annotate: input mask is NULL");
    const Intrinsics& k = in.intrinsics;
    check_range("annotate.intrinsics.width", k.width, 1, SGG_MAX_IMAGE_SIDE);
    check_range("annotate.intrinsics.height", k.height, 1, SGG_MAX_IMAGE_SIDE);
    check_range("annotate.intrinsics.fx", k.fx, 1e-6, 1e9);
    check_range("annotate.intrinsics.fy", k.fy, 1e-6, 1e9);
    std::vector<int32_t> ids;
    for (const auto& object : in.objects) {
        if (!object.mesh) throw Error(kNullPointer, "annotate: object mesh is NULL");
        check_range("annotate.objects.instance_id", object.instance_id, 1, kBinInstance - 1);
        ids.push_back(object.instance_id);
    }
    std::sort(ids.begin(), ids.end());
    if (std::adjacent_find(ids.begin(), ids.end()) != ids.end())
        throw Error(kInvalidArgument, "annotate: two objects share instance id " +
                                          std::to_string(*std::adjacent_find(ids.begin(), ids.end())));
}

}  // namespace

AnnotateInput annotate_input(const ViewScene& view, const Intrinsics& intrinsics, const uint8_t* mask) {
    AnnotateInput in;
    in.intrinsics = intrinsics;
    for (size_t i = 0; i < view.object_meshes.size(); ++i)
        in.objects.push_back(AnnotateObject{&view.object_meshes[i], int32_t(i + 1)});
    in.scene = &view.rtc;
    in.mask = mask;
    return in;
}

float grasp_angle(double dx, double dy) {
    double angle = std::fmod(std::atan2(-dy, dx) + 0.5 * kPi, kPi);
    if (angle < 0) angle += kPi;  // Python's % is non-negative, C's fmod keeps the sign
    float result = float(angle - 0.5 * kPi);
    // Rounding to float can land exactly on +pi/2, which the half-open range excludes.
    if (result >= float(0.5 * kPi)) result = -float(0.5 * kPi);
    return result;
}

float finger_clearance(float distance, const AnnotateParams& p) {
    const float room = 0.5f * (p.gripper_max_opening - distance);  // the most the gripper allows
    if (!(room >= kMinFingerClearance)) return -1.0f;
    return std::min(std::max(kMinFingerClearance, 0.5f * p.opening_margin * distance), room);
}

void validate_annotate_params(const AnnotateParams& p) {
#define SGG_CHECK(field, lo, hi) SGG_CHECK_BOUND(p, "annotation.", field, lo, hi)
    SGG_ANNOTATE_BOUNDS(SGG_CHECK)
#undef SGG_CHECK
    if (!(p.min_opening >= 0.0f && p.min_opening < p.gripper_max_opening))
        throw Error(kInvalidArgument, "annotation.min_opening = " + std::to_string(p.min_opening) +
                                          " is out of range [0, annotation.gripper_max_opening = " +
                                          std::to_string(p.gripper_max_opening) + ")");
}

std::vector<Grasp> annotate_grasps(const AnnotateInput& in, const AnnotateParams& p,
                                   uint64_t seed) {
    validate_annotate_params(p);
    validate_input(in);
    Annotator annotator(in, p);

    std::vector<ObjectData> objects(in.objects.size());
    std::vector<PairCandidate> pairs;
    for (size_t o = 0; o < in.objects.size(); ++o) {
        const Mesh& mesh = *in.objects[o].mesh;
        if (mesh.empty()) continue;
        // One stream per instance id: an object's candidates do not depend on the others.
        objects[o].contacts =
            sample_contacts(mesh, p, derive_seed(seed, uint64_t(in.objects[o].instance_id)));
        const Vec3d com = centre_of_mass(mesh);
        objects[o].projected_com = com.z() > 0 ? in.intrinsics.project(com)
                                               : Eigen::Vector2d(in.intrinsics.cx, in.intrinsics.cy);
        // The open fingers need at least kMinFingerClearance on each side within the gripper.
        const double max_opening = std::min(double(p.gripper_max_opening) - 2.0 * kMinFingerClearance,
                                            kShapeOpeningSlack * footprint_minor_width(mesh));
        annotator.collect_pairs(int32_t(o), objects[o], max_opening, pairs);
    }

    // Step 4 pruning: per tile, the lowest-score pair that passes the jaw-mask and finger
    // checks. Checking lazily in score order keeps the ray casts to a few per tile.
    std::sort(pairs.begin(), pairs.end());
    std::vector<Grasp> grasps;
    for (size_t i = 0; i < pairs.size();) {
        size_t end = i;
        while (end < pairs.size() && pairs[end].tile == pairs[i].tile) ++end;
        const size_t last_try = std::min(end, i + kMaxTriesPerTile);
        for (size_t k = i; k < last_try; ++k) {
            Grasp g;
            if (annotator.make_grasp(pairs[k], objects[pairs[k].object], g)) {
                grasps.push_back(g);
                break;
            }
        }
        i = end;
    }
    std::sort(grasps.begin(), grasps.end(), [](const Grasp& x, const Grasp& y) {
        return std::tie(x.score, x.center_y, x.center_x) < std::tie(y.score, y.center_y, y.center_x);
    });
    if (grasps.size() > size_t(p.max_grasps)) grasps.resize(size_t(p.max_grasps));
    return grasps;
}

}  // namespace sgg::detail
