#include "annotate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include "error.hpp"
#include "rng.hpp"

namespace sgg::detail {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

// Edges bending more than this are modelled features (box edges, rims), not the facets
// of a tessellated curved surface, so they do not widen the normal tolerance.
constexpr double kCreaseAngle = 30.0 * kDegToRad;
// The shape-derived maximum opening is this factor times the object's footprint width
// across its minor principal axis: wide enough for grasps oblique within the friction
// cone, narrow enough to forbid end-to-end grasps along a long object.
constexpr double kShapeOpeningSlack = 1.2;
// Spacing of the vertical rays sampling each finger volume against the support and the bin
// (the objects' triangles are tested exactly, see finger_in_object).
constexpr float kFingerRaySpacing = 0.004f;
// A finger volume may graze an object's surface by this much (metres) at the contact's
// height: float rounding of surfaces the finger only touches.
constexpr float kFingerTouchTolerance = 1e-4f;
// The exact finger test buckets each object's triangles in an x-y grid of cells at least this
// large (metres), at most kFingerGridMaxCells a side.
constexpr float kFingerGridCell = 0.004f;
constexpr int kFingerGridMaxCells = 64;
// Rectangles tried per tile, in score order, before the tile is given up: bounds the
// ray casting when every good candidate of a tile is blocked.
constexpr int kMaxTriesPerTile = 32;

// Candidate contacts of one object, structure-of-arrays for the pair loop.
struct Contacts {
    std::vector<float> px, py, pz, nx, ny, nz;
    size_t size() const { return px.size(); }
    void push(const Vec3f& p, const Vec3f& n) {
        px.push_back(p.x()); py.push_back(p.y()); pz.push_back(p.z());
        nx.push_back(n.x()); ny.push_back(n.y()); nz.push_back(n.z());
    }
    Vec3f point(size_t i) const { return {px[i], py[i], pz[i]}; }
    Vec3f normal(size_t i) const { return {nx[i], ny[i], nz[i]}; }
};

// Largest bend (angle between unit normals) from each face to its edge-neighbours that
// are part of the same smooth surface (bend below kCreaseAngle), for the faces in
// `considered`; others get 0. This is our cheap stand-in for the paper's principal
// curvature: on a tessellated surface a facet's normal is only the chord normal, and the
// true surface normal sweeps half that bend to either side across the facet.
std::vector<float> smooth_bend(const Mesh& mesh, const std::vector<Vec3f>& unit_normals,
                               const std::vector<char>& considered) {
    struct EdgeFace {
        uint64_t key;
        int32_t face;
        bool operator<(const EdgeFace& o) const { return std::tie(key, face) < std::tie(o.key, o.face); }
    };
    std::vector<EdgeFace> edges;
    for (size_t f = 0; f < mesh.triangles.size(); ++f) {
        if (!considered[f]) continue;
        const auto& t = mesh.triangles[f];
        for (int e = 0; e < 3; ++e) {
            const uint32_t a = uint32_t(t[e]), b = uint32_t(t[(e + 1) % 3]);
            edges.push_back({(uint64_t(std::min(a, b)) << 32) | std::max(a, b), int32_t(f)});
        }
    }
    std::sort(edges.begin(), edges.end());
    std::vector<float> bend(mesh.triangles.size(), 0.0f);
    const float cos_crease = float(std::cos(kCreaseAngle));
    for (size_t i = 0; i < edges.size();) {
        size_t j = i + 1;
        while (j < edges.size() && edges[j].key == edges[i].key) ++j;
        if (j - i == 2) {  // a manifold edge between two considered faces
            const int fa = edges[i].face, fb = edges[i + 1].face;
            const float c = std::clamp(unit_normals[fa].dot(unit_normals[fb]), -1.0f, 1.0f);
            if (c > cos_crease) {
                const float angle = std::acos(c);
                bend[fa] = std::max(bend[fa], angle);
                bend[fb] = std::max(bend[fb], angle);
            }
        }
        i = j;
    }
    return bend;
}

// Step 1: N contact candidates, area-uniform over the faces whose normal is perpendicular
// to the camera z-axis within the tolerance, each with its exact face normal.
Contacts sample_contacts(const Mesh& mesh, const AnnotateParams& p, uint64_t seed) {
    Contacts out;
    const size_t faces = mesh.triangles.size();
    const double tolerance = p.normal_tolerance_deg * kDegToRad;
    std::vector<Vec3f> unit_normals(faces);
    std::vector<double> elevation(faces);  // angle between normal and image plane
    std::vector<double> area(faces);
    // A face can pass only if elevation - bend/2 <= tolerance with bend < crease; its smooth
    // neighbours are then within another crease angle, so the adjacency search needs no more.
    const double considered_limit = tolerance + 1.5 * kCreaseAngle;
    std::vector<char> considered(faces, 0);
    for (size_t f = 0; f < faces; ++f) {
        const Vec3f n = mesh.face_normal_area(f);
        const float length = n.norm();
        area[f] = 0.5 * length;
        if (!(length > 0)) continue;
        unit_normals[f] = n / length;
        elevation[f] = std::asin(std::min(1.0f, std::abs(unit_normals[f].z())));
        considered[f] = elevation[f] <= considered_limit;
    }
    const std::vector<float> bend = smooth_bend(mesh, unit_normals, considered);

    std::vector<double> cumulative_area;
    std::vector<int32_t> face_of;
    double total = 0;
    for (size_t f = 0; f < faces; ++f) {
        if (!considered[f] || area[f] <= 0) continue;
        if (elevation[f] - 0.5 * bend[f] > tolerance) continue;
        total += area[f];
        cumulative_area.push_back(total);
        face_of.push_back(int32_t(f));
    }
    if (face_of.empty()) return out;

    Rng rng(seed);
    for (int32_t k = 0; k < p.candidates_per_object; ++k) {
        const double pick = rng.uniform() * total;
        const size_t slot = std::min(
            size_t(std::upper_bound(cumulative_area.begin(), cumulative_area.end(), pick) -
                   cumulative_area.begin()),
            face_of.size() - 1);
        const int32_t f = face_of[slot];
        const auto& t = mesh.triangles[f];
        const double s = std::sqrt(rng.uniform()), r = rng.uniform();
        const Vec3d point = (1 - s) * mesh.vertices[t[0]].cast<double>() +
                            s * (1 - r) * mesh.vertices[t[1]].cast<double>() +
                            s * r * mesh.vertices[t[2]].cast<double>();
        if (point.z() <= 0) continue;  // behind the camera: cannot be projected
        out.push(point.cast<float>(), unit_normals[f]);
    }
    return out;
}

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

    explicit TriangleSoup(const Mesh& mesh) {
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
    int cell_x(float x) const { return std::clamp(int(std::floor((x - origin.x()) / cell)), 0, nx - 1); }
    int cell_y(float y) const { return std::clamp(int(std::floor((y - origin.y()) / cell)), 0, ny - 1); }
};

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

class Annotator {
public:
    Annotator(const AnnotateInput& in, const AnnotateParams& p) : in_(in), p_(p) {
        // Fingers start above everything in the scene (the camera side) and descend along +z.
        ray_start_z_ = std::min(0.0f, in.scene->lower_z()) - 0.01f;
        soups_.reserve(in.objects.size());
        for (const auto& o : in.objects) soups_.emplace_back(*o.mesh);
    }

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
        return !finger_in_object(a, -axis, clearance) && !finger_in_object(b, axis, clearance) &&
               finger_clear(a, -axis, clearance) && finger_clear(b, axis, clearance);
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

    // Step 3: the finger volume (finger_thickness along `outward` starting `clearance` outside
    // the contact, finger_width across it), swept from above the scene down to the contact's
    // height, must hit nothing; sampled by a grid of vertical rays.
    bool finger_clear(const Vec3f& contact, const Vec3f& outward, float clearance) const {
        const Vec3f across(-outward.y(), outward.x(), 0.0f);
        const float depth = contact.z() - ray_start_z_;
        if (!(depth > 0)) return false;
        const int n_thick = 1 + std::max(1, int(std::ceil(p_.finger_thickness / kFingerRaySpacing)));
        const int n_wide = 1 + std::max(1, int(std::ceil(p_.finger_width / kFingerRaySpacing)));
        const Vec3f down(0.0f, 0.0f, 1.0f);
        for (int i = 0; i < n_thick; ++i) {
            const float s = clearance + p_.finger_thickness * float(i) / float(n_thick - 1);
            for (int j = 0; j < n_wide; ++j) {
                const float t = p_.finger_width * (float(j) / float(n_wide - 1) - 0.5f);
                Vec3f origin = contact + s * outward + t * across;
                origin.z() = ray_start_z_;
                if (in_.scene->occluded(origin, down, 0.0f, depth)) return false;
            }
        }
        return true;
    }

    // Step 3 against the objects, exactly: does any object triangle (the grasped object's
    // own included: a rim or fin above the contact) reach into the finger volume, i.e. the
    // finger's footprint (finger_thickness along `outward` from `clearance` outside the
    // contact, finger_width across) from above the scene down to the contact's height? Each
    // triangle is clipped to the footprint's four vertical planes; the finger is blocked if
    // the clipped part rises above the contact (camera z smaller). A finger box between two
    // of the rays of finger_clear is not missed here.
    bool finger_in_object(const Vec3f& contact, const Vec3f& outward, float clearance) const {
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
        for (const TriangleSoup& soup : soups_) {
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
                            if (q.z() < top) return true;
                    }
                }
        }
        return false;
    }

    const AnnotateInput& in_;
    const AnnotateParams& p_;
    float ray_start_z_;
    std::vector<TriangleSoup> soups_;
};

void validate_input(const AnnotateInput& in) {
    if (!in.scene) throw Error(kNullPointer, "annotate: input scene is NULL");
    if (!in.mask) throw Error(kNullPointer, "annotate: input mask is NULL");
    const Intrinsics& k = in.intrinsics;
    check_range("annotate.intrinsics.width", k.width, 1, 1 << 15);
    check_range("annotate.intrinsics.height", k.height, 1, 1 << 15);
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
    check_range("annotate.candidates_per_object", p.candidates_per_object, 2, 4096);
    check_range("annotate.friction", p.friction, 1e-3f, 10.0f);
    check_range("annotate.normal_tolerance_deg", p.normal_tolerance_deg, 0.0f, 90.0f);
    check_range("annotate.line_tolerance_deg", p.line_tolerance_deg, 0.0f, 90.0f);
    check_range("annotate.gripper_max_opening", p.gripper_max_opening, 1e-3f, 2.0f);
    check_range("annotate.finger_width", p.finger_width, 1e-4f, 0.5f);
    check_range("annotate.finger_thickness", p.finger_thickness, 1e-4f, 0.5f);
    check_range("annotate.opening_margin", p.opening_margin, 0.0f, 4.0f);
    check_range("annotate.jaw_fraction", p.jaw_fraction, 0.01f, 4.0f);
    check_range("annotate.tiles_x", p.tiles_x, 1, 4096);
    check_range("annotate.tiles_y", p.tiles_y, 1, 4096);
    check_range("annotate.weight_distance", p.weight_distance, 0.0f, 1e3f);
    check_range("annotate.weight_antipodality", p.weight_antipodality, 0.0f, 1e3f);
    check_range("annotate.max_grasps", p.max_grasps, 1, 1 << 20);
    if (!(p.min_opening >= 0.0f && p.min_opening < p.gripper_max_opening))
        throw Error(kInvalidArgument, "annotate.min_opening = " + std::to_string(p.min_opening) +
                                          " is out of range [0, annotate.gripper_max_opening = " +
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
