#include "annotate/annotate_fingers.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/ray_scene.hpp"

namespace sgg::detail {

namespace {

// Spacing of the vertical rays sampling each finger volume against the support and the bin
// (the objects' triangles are tested exactly, see object_in_finger).
constexpr float kFingerRaySpacing = 0.004f;
// A finger volume may graze an object's surface by this much (metres) at the contact's
// height: float rounding of surfaces the finger only touches.
constexpr float kFingerTouchTolerance = 1e-4f;
// The exact finger test buckets each object's triangles in an x-y grid of cells at least this
// large (metres), at most kFingerGridMaxCells a side.
constexpr float kFingerGridCell = 0.004f;
constexpr int kFingerGridMaxCells = 64;

// Clips the polygon to {p : dot(p.xy, normal) <= limit} (a vertical half-space).
void clip_polygon(std::vector<Vec3f>& poly, const Eigen::Vector2f& normal, float limit, std::vector<Vec3f>& scratch) {
    scratch.clear();
    for (size_t i = 0; i < poly.size(); ++i) {
        const Vec3f& a = poly[i];
        const Vec3f& b = poly[(i + 1) % poly.size()];
        const float da = normal.dot(a.head<2>()) - limit, db = normal.dot(b.head<2>()) - limit;
        if (da <= 0) scratch.push_back(a);
        if ((da < 0 && db > 0) || (da > 0 && db < 0)) scratch.push_back(a + (da / (da - db)) * (b - a));
    }
    poly.swap(scratch);
}

}  // namespace

TriangleSoup::TriangleSoup(const Mesh& mesh) {
    corners.reserve(3 * mesh.triangles.size());
    xy_bounds.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) {
        Eigen::AlignedBox3f b;
        for (int k = 0; k < 3; ++k) {
            corners.push_back(mesh.vertices[t[k]]);
            b.extend(mesh.vertices[t[k]]);
        }
        bounds.extend(b);
        xy_bounds.emplace_back(b.min().x(), b.min().y(), b.max().x(), b.max().y());
    }
    if (bounds.isEmpty()) return;
    origin = bounds.min().head<2>();
    const Eigen::Vector2f extent = bounds.sizes().head<2>();
    cell = std::max(kFingerGridCell, extent.maxCoeff() / float(kFingerGridMaxCells));
    nx = std::min(kFingerGridMaxCells, int(extent.x() / cell) + 1);
    ny = std::min(kFingerGridMaxCells, int(extent.y() / cell) + 1);
    std::vector<uint32_t> count(size_t(nx) * ny + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1) {
            cell_start.assign(count.size(), 0);
            for (size_t c = 0; c + 1 < count.size(); ++c) cell_start[c + 1] = cell_start[c] + count[c];
            cell_items.resize(cell_start.back());
            std::fill(count.begin(), count.end(), 0);
        }
        for (size_t f = 0; f < xy_bounds.size(); ++f) {
            const Eigen::Vector4f& b = xy_bounds[f];
            for (int iy = cell_y(b[1]); iy <= cell_y(b[3]); ++iy)
                for (int ix = cell_x(b[0]); ix <= cell_x(b[2]); ++ix) {
                    const size_t c = size_t(iy) * nx + ix;
                    if (pass == 1) cell_items[cell_start[c] + count[c]] = uint32_t(f);
                    ++count[c];
                }
        }
    }
}

FingerTest::FingerTest(const AnnotateInput& in, const AnnotateParams& p) : in_(in), p_(p) {
    // Fingers start above everything in the scene (the camera side) and descend along +z.
    ray_start_z_ = std::min(0.0f, in.scene->lower_z()) - 0.01f;
    soups_.reserve(in.objects.size());
    for (const auto& o : in.objects) soups_.emplace_back(*o.mesh);
}

// Step 3: the finger volume (finger_thickness along `outward` starting `clearance` outside
// the contact, finger_width across it), swept from above the scene down to the contact's
// height, must hit nothing; sampled by a grid of vertical rays.
bool FingerTest::rays_blocked(const Vec3f& contact, const Vec3f& outward, float clearance, int32_t* hit) const {
    const Vec3f across(-outward.y(), outward.x(), 0.0f);
    const float depth = contact.z() - ray_start_z_;
    if (!(depth > 0)) {  // the contact is above everything: no room to descend
        if (hit) *hit = kSupportInstance;
        return true;
    }
    const int n_thick = 1 + std::max(1, int(std::ceil(p_.finger_thickness / kFingerRaySpacing)));
    const int n_wide = 1 + std::max(1, int(std::ceil(p_.finger_width / kFingerRaySpacing)));
    const Vec3f down(0.0f, 0.0f, 1.0f);
    for (int i = 0; i < n_thick; ++i) {
        const float s = clearance + p_.finger_thickness * float(i) / float(n_thick - 1);
        for (int j = 0; j < n_wide; ++j) {
            const float t = p_.finger_width * (float(j) / float(n_wide - 1) - 0.5f);
            Vec3f origin = contact + s * outward + t * across;
            origin.z() = ray_start_z_;
            if (!hit) {
                if (in_.scene->occluded(origin, down, 0.0f, depth)) return true;
                continue;
            }
            EmbreeScene::Hit first;
            if (in_.scene->intersect(origin, down, 0.0f, depth, first)) {
                *hit = in_.scene->instance_of(first.geom_id);
                return true;
            }
        }
    }
    return false;
}

int32_t rectangle_blocker(const AnnotateInput& in, const AnnotateParams& p, float center_x, float center_y,
                          float angle, float opening, float depth) {
    const FingerTest fingers(in, p);
    const Intrinsics& k = in.intrinsics;
    // GG-CNN's angle: the opening axis is (cos a, -sin a) in image (column, row).
    const double du = 0.5 * double(opening) * std::cos(double(angle)), dv = -0.5 * double(opening) * std::sin(double(angle));
    const Vec3d centre = k.unproject(center_x, center_y, depth);
    for (double side : {-1.0, 1.0}) {
        const Vec3d face = k.unproject(double(center_x) + side * du, double(center_y) + side * dv, depth);
        const Vec3d outward = face - centre;  // horizontal: both lie at the same depth
        if (!(outward.norm() > 0)) return kSupportInstance;  // no opening: no finger gap
        const int32_t hit = fingers.blocker(face.cast<float>(), outward.normalized().cast<float>(), 0.0f);
        if (hit != kNoBlocker) return hit;
    }
    return kNoBlocker;
}

int32_t FingerTest::blocker(const Vec3f& contact, const Vec3f& outward, float clearance) const {
    const int object = object_in_finger(contact, outward, clearance);
    if (object >= 0) return in_.objects[size_t(object)].instance_id;
    int32_t hit = kNoBlocker;
    rays_blocked(contact, outward, clearance, &hit);
    return hit;
}

// Step 3 against the objects, exactly: does any object triangle (the grasped object's
// own included: a rim or fin above the contact) reach into the finger volume, i.e. the
// finger's footprint (finger_thickness along `outward` from `clearance` outside the
// contact, finger_width across) from above the scene down to the contact's height? Each
// triangle is clipped to the footprint's four vertical planes; the finger is blocked if
// the clipped part rises above the contact (camera z smaller). A finger box between two
// of the rays of finger_clear is not missed here.
int FingerTest::object_in_finger(const Vec3f& contact, const Vec3f& outward, float clearance) const {
    const Eigen::Vector2f out = outward.head<2>(), across(-out.y(), out.x());
    const Eigen::Vector2f c = contact.head<2>();
    const float half_width = 0.5f * p_.finger_width;
    const float near = out.dot(c) + clearance, far = near + p_.finger_thickness;
    const float mid_across = across.dot(c);
    // The footprint's x-y bounds.
    Eigen::Vector2f lo(std::numeric_limits<float>::max(), std::numeric_limits<float>::max()), hi = -lo;
    for (float s : {near, far})
        for (float t : {-half_width, half_width}) {
            const Eigen::Vector2f q = s * out + (mid_across + t) * across;
            lo = lo.cwiseMin(q);
            hi = hi.cwiseMax(q);
        }
    const float top = contact.z() - kFingerTouchTolerance;  // the finger's lowest point
    std::vector<Vec3f> poly, scratch;
    for (size_t object = 0; object < soups_.size(); ++object) {
        const TriangleSoup& soup = soups_[object];
        if (soup.bounds.isEmpty() || soup.bounds.min().z() >= top || soup.bounds.max().x() < lo.x() ||
            soup.bounds.min().x() > hi.x() || soup.bounds.max().y() < lo.y() || soup.bounds.min().y() > hi.y())
            continue;
        // Each triangle is tested once: in the cell holding the low corner of its bounds'
        // overlap with the footprint's bounds.
        const int ix0 = soup.cell_x(lo.x()), ix1 = soup.cell_x(hi.x());
        const int iy0 = soup.cell_y(lo.y()), iy1 = soup.cell_y(hi.y());
        for (int iy = iy0; iy <= iy1; ++iy)
            for (int ix = ix0; ix <= ix1; ++ix) {
                const size_t c = size_t(iy) * soup.nx + ix;
                for (uint32_t k = soup.cell_start[c]; k < soup.cell_start[c + 1]; ++k) {
                    const uint32_t f = soup.cell_items[k];
                    const Eigen::Vector4f& b = soup.xy_bounds[f];
                    if (b[2] < lo.x() || b[0] > hi.x() || b[3] < lo.y() || b[1] > hi.y()) continue;
                    if (soup.cell_x(std::max(b[0], lo.x())) != ix || soup.cell_y(std::max(b[1], lo.y())) != iy)
                        continue;
                    const Vec3f* v = &soup.corners[3 * size_t(f)];
                    if (std::min({v[0].z(), v[1].z(), v[2].z()}) >= top) continue;
                    poly.assign(v, v + 3);
                    clip_polygon(poly, out, far, scratch);
                    if (!poly.empty()) clip_polygon(poly, -out, -near, scratch);
                    if (!poly.empty()) clip_polygon(poly, across, mid_across + half_width, scratch);
                    if (!poly.empty()) clip_polygon(poly, -across, -(mid_across - half_width), scratch);
                    for (const Vec3f& q : poly)
                        if (q.z() < top) return int(object);
                }
            }
    }
    return -1;
}

}  // namespace sgg::detail
