// support_gaps (declared in physics.hpp): how far each dropped object stands above what
// is below it, measured with vertical rays on the exact meshes (EmbreeScene, so the hit
// distances are the library's own and the same on any Embree kernel set).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.hpp"
#include "scene/physics.hpp"

namespace sgg::detail {

namespace {

// The rays start this far on the far side of the sampled surface, so that a point already
// in contact (inside the other body by up to the contact layer or kMaxPenetration) still
// sees that body's surface in front of it; the distance is subtracted again.
constexpr double kRayOffset = 0.003;
constexpr double kRayLength = 2.0;
// Faces whose unit normal has a z component above this are not the underside (down rays),
// below minus this not a top side (up rays): vertical faces count for both, since an object
// can rest on an edge.
constexpr double kFacingSlack = 0.05;
constexpr int kMaxSubdivisions = 64;

// Distance to the first hit along +z (up) or -z from origin, or infinity.
double vertical_hit(const EmbreeScene& scene, const Vec3d& origin, bool up) {
    EmbreeScene::Hit hit;
    return scene.intersect(origin.cast<float>(), Vec3f(0, 0, up ? 1.0f : -1.0f), 0.0f, float(kRayLength), hit)
               ? double(hit.t)
               : std::numeric_limits<double>::infinity();
}

// Calls f(point) on a barycentric grid over the triangle, points at most `spacing` apart
// along each edge (coarser for triangles longer than kMaxSubdivisions * spacing), until f
// returns false; returns false if it did.
template <class F>
bool sample_triangle(const Vec3d& a, const Vec3d& b, const Vec3d& c, double spacing, F&& f) {
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int n = std::clamp(int(std::ceil(longest / spacing)), 1, kMaxSubdivisions);
    for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j) {
            const double u = double(i) / n, v = double(j) / n;
            if (!f(Vec3d(a + u * (b - a) + v * (c - a)))) return false;
        }
    return true;
}

// Whether triangle t of `mesh` faces down (down = true) or up, as the rays sample it: a
// non-degenerate one whose unit normal's z is at most kFacingSlack (down) or at least
// -kFacingSlack (up).
bool faces(const Mesh& mesh, const Eigen::Vector3i& t, bool down) {
    const Vec3d a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
                c = mesh.vertices[t[2]].cast<double>();
    const Vec3d n = (b - a).cross(c - a);
    const double length = n.norm();
    if (!(length > 0)) return false;
    const double nz = n.z() / length;
    return down ? !(nz > kFacingSlack) : !(nz < -kFacingSlack);
}

// Calls f(point) on the triangles of `mesh` that face down (down = true) or up, until f
// returns false; returns false if it did. The triangles nearest the other side come first
// (lowest first going down, highest first going up): those are where a resting object
// touches its support, so a caller that stops at the first contact stops early.
template <class F>
bool sample_faces(const Mesh& mesh, bool down, double spacing, F&& f) {
    std::vector<std::pair<float, size_t>> facing;  // (height key, triangle)
    for (size_t i = 0; i < mesh.triangles.size(); ++i) {
        const auto& t = mesh.triangles[i];
        if (!faces(mesh, t, down)) continue;
        const float low = std::min({mesh.vertices[t[0]].z(), mesh.vertices[t[1]].z(), mesh.vertices[t[2]].z()});
        const float high = std::max({mesh.vertices[t[0]].z(), mesh.vertices[t[1]].z(), mesh.vertices[t[2]].z()});
        facing.emplace_back(down ? low : -high, i);
    }
    std::sort(facing.begin(), facing.end());
    for (const auto& entry : facing) {
        const Eigen::Vector3i& t = mesh.triangles[entry.second];
        if (!sample_triangle(mesh.vertices[t[0]].cast<double>(), mesh.vertices[t[1]].cast<double>(),
                             mesh.vertices[t[2]].cast<double>(), spacing, f))
            return false;
    }
    return true;
}

constexpr float kGroundHalf = 50.0f;  // the ground quad's half size, metres

Mesh ground_quad() {
    constexpr float h = kGroundHalf;
    Mesh m;
    m.vertices = {Vec3f(-h, -h, 0), Vec3f(h, -h, 0), Vec3f(h, h, 0), Vec3f(-h, h, 0)};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

// How far above the floor the lowest corner of the object's down-facing triangles lies
// (the corners sample_faces samples, on the same posed mesh), among those the floor lies
// beneath: the ground quad, or in a bin the floor box's top; infinity if none. The down ray
// from such a corner, which starts above the floor, meets the floor or something nearer.
double down_corner_above_floor(const Mesh& mesh, const Bin& bin) {
    constexpr double kInside = 1e-6;  // metres inside the floor's edges
    // The floor's extent in x and y: the ground quad's, or the bin floor box's.
    Eigen::Vector2d centre(0, 0), half(kGroundHalf, kGroundHalf);
    if (bin.present) {
        const Bin::Box floor_box = bin.boxes()[Bin::kFloorIndex];
        centre = floor_box.centre.head<2>();
        half = floor_box.half.head<2>();
    }
    const double floor = bin.floor_top();
    double lowest = std::numeric_limits<double>::infinity();
    for (const auto& t : mesh.triangles) {
        if (!faces(mesh, t, true)) continue;
        for (int k = 0; k < 3; ++k) {
            const Vec3d p = mesh.vertices[t[k]].cast<double>();
            const bool over_floor = ((p.head<2>() - centre).cwiseAbs().array() < half.array() - kInside).all();
            // Above the floor by more than -kRayOffset / 2: the ray starts above the floor's top.
            const double height = p.z() - floor;
            if (over_floor && height > -0.5 * kRayOffset) lowest = std::min(lowest, height);
        }
    }
    return lowest;
}

// The smallest vertical distance from object i to what is below it, or the first one found
// that is at most `enough` (the rays stop there).
double object_gap(const std::vector<Mesh>& world, size_t i, const Bin& bin, const std::vector<Mesh>& bin_parts,
                  const EmbreeDevice& device, double spacing, double enough) {
    if (enough > 0) {
        // Some ray is certain to find a distance of at most `enough` when a sampled corner is
        // that close to the floor beneath it: that corner's own ray, which may meet something
        // nearer. So the answer needs no scene: the corner's height plus a margin for the
        // rays' float rounding (about 1e-9 m), which is at least the smallest gap and at most
        // `enough`. That is most objects the drop measures: those the separation lifted only
        // out of the floor.
        constexpr double kRounding = 1e-6;
        const double above_floor = down_corner_above_floor(world[i], bin);
        if (above_floor <= enough - kRounding) return above_floor + kRounding;
    }
    double gap = std::numeric_limits<double>::infinity();
    auto record = [&](double distance) {
        gap = std::min(gap, distance);
        return gap > enough;  // keep casting
    };
    {
        // Down from the object's underside onto everything else.
        EmbreeScene below(device);
        below.add_mesh(ground_quad(), kSupportInstance);
        for (const Mesh& part : bin_parts) below.add_mesh(part, kBinInstance);
        for (size_t j = 0; j < world.size(); ++j)
            if (j != i) below.add_mesh(world[j], int32_t(j + 1));
        below.commit();
        const bool all_cast = sample_faces(world[i], true, spacing, [&](const Vec3d& p) {
            return record(vertical_hit(below, p + Vec3d(0, 0, kRayOffset), false) - kRayOffset);
        });
        if (!all_cast) return gap;
    }
    // Up from the top sides of the other objects, and from the bin's edges, onto the
    // object: a corner or edge beneath a face that the down rays step over.
    EmbreeScene self(device);
    self.add_mesh(world[i], int32_t(i + 1));
    self.commit();
    auto up = [&](const Vec3d& q) {
        return record(vertical_hit(self, q - Vec3d(0, 0, kRayOffset), true) - kRayOffset);
    };
    for (size_t j = 0; j < world.size(); ++j)
        if (j != i && !sample_faces(world[j], false, spacing, up)) return gap;
    for (const Mesh& part : bin_parts)
        for (const auto& t : part.triangles)
            for (int k = 0; k < 3; ++k) {
                const Vec3d a = part.vertices[t[k]].cast<double>(), b = part.vertices[t[(k + 1) % 3]].cast<double>();
                const int n = std::clamp(int(std::ceil((b - a).norm() / spacing)), 1, 4096);
                for (int s = 0; s <= n; ++s)
                    if (!up(a + (b - a) * (double(s) / n))) return gap;
            }
    return gap;
}

}  // namespace

std::vector<double> support_gaps(const Scene& scene, const EmbreeDevice& device, double spacing,
                                 const std::vector<bool>* only, double enough) {
    if (!(spacing > 0)) throw Error(kInvalidArgument, "support_gaps: spacing must be positive");
    const size_t count = scene.objects.size();
    std::vector<Mesh> world;
    world.reserve(count);
    for (const auto& obj : scene.objects) world.push_back(world_mesh(obj));
    const std::vector<Mesh> bin_parts = scene.bin.parts();
    std::vector<double> gaps(count, std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < count; ++i) {
        if (only && !(i < only->size() && (*only)[i])) {
            gaps[i] = 0;
            continue;
        }
        gaps[i] = std::max(0.0, object_gap(world, i, scene.bin, bin_parts, device, spacing, enough));
    }
    return gaps;
}

}  // namespace sgg::detail
