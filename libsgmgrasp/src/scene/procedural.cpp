#include "scene/procedural.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string>

#include "core/error.hpp"
#include "scene/random_objects.hpp"

namespace sgg::detail {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kCm = 0.01;

using Params = std::array<float, 8>;
using Rows = std::vector<std::vector<Vec3d>>;

// A family's shape builder: draws its parameters from `rng` (always into named
// locals, one statement each, because the evaluation order of function arguments is
// unspecified and would make the draw order compiler-dependent), records them in
// `params` and returns the mesh in its canonical pose (not yet centred).
using BuildFn = Mesh (*)(Rng& rng, int detail, Params& params);

double cm(Rng& rng, double lo, double hi) { return rng.uniform(lo, hi) * kCm; }

Params pack(std::initializer_list<double> values) {
    Params p{};
    size_t i = 0;
    for (double v : values) p[i++] = float(v);
    return p;
}

[[noreturn]] void internal_error(const std::string& what) {
    throw Error(kInternal, "procedural: " + what);
}

Eigen::Affine3d at(double x, double y, double z) {
    return Eigen::Affine3d(Eigen::Translation3d(x, y, z));
}
Eigen::Affine3d rotation(double radians, const Vec3d& axis) {
    return Eigen::Affine3d(Eigen::AngleAxisd(radians, axis));
}
// Common rotations of parts built along z: onto +x (about y) and onto +y (about x).
Eigen::Affine3d z_to_x() { return rotation(kPi / 2, Vec3d::UnitY()); }
Eigen::Affine3d z_to_y() { return rotation(-kPi / 2, Vec3d::UnitX()); }
// Maps the xy plane onto the xz plane (y -> z), e.g. an outline drawn in (x, z).
Eigen::Affine3d xy_to_xz() { return rotation(kPi / 2, Vec3d::UnitX()); }

Mesh placed(Mesh part, const Eigen::Affine3d& pose) {
    part.transform(pose);
    return part;
}

Mesh combine(std::initializer_list<Mesh> parts) {
    Mesh all;
    for (const Mesh& part : parts) all.append(part);
    return all;
}

// cos/sin of k/n of a full turn, exact at multiples of a quarter turn so that extents
// along the axes are not shortened by rounding.
Vec2d unit_circle(double angle) {
    double c = std::cos(angle), s = std::sin(angle);
    if (std::abs(c) < 1e-15) c = 0;
    if (std::abs(s) < 1e-15) s = 0;
    return {c, s};
}

// Signed power used by superellipsoids: sign(v)·|v|^e.
double signed_pow(double v, double e) { return std::copysign(std::pow(std::abs(v), e), v); }

// Connects consecutive rows of points (row j-th point at the j-th angle, increasing
// counter-clockwise about z; a row of one point is a pole) into triangles whose
// outward side is to the right of the row-to-row direction, as in revolve().
Mesh stitch_rows(const Rows& rows, bool wrap_rows, bool wrap_columns) {
    Mesh mesh;
    std::vector<int> first(rows.size());
    size_t columns = 1;
    for (size_t i = 0; i < rows.size(); ++i) {
        first[i] = int(mesh.vertices.size());
        for (const Vec3d& p : rows[i]) mesh.vertices.push_back(p.cast<float>());
        columns = std::max(columns, rows[i].size());
    }
    auto id = [&](size_t row, size_t column) {
        return rows[row].size() == 1 ? first[row] : first[row] + int(column % columns);
    };
    const size_t row_pairs = wrap_rows ? rows.size() : rows.size() - 1;
    const size_t column_pairs = wrap_columns ? columns : columns - 1;
    for (size_t i = 0; i < row_pairs; ++i) {
        const size_t next = (i + 1) % rows.size();
        for (size_t j = 0; j < column_pairs; ++j) {
            const int a = id(i, j), b = id(i, j + 1), c = id(next, j + 1), d = id(next, j);
            if (rows[i].size() > 1) mesh.triangles.emplace_back(a, b, c);
            if (rows[next].size() > 1) mesh.triangles.emplace_back(a, c, d);
        }
    }
    return mesh;
}

void check_profile_points(const Profile& profile) {
    for (size_t i = 0; i + 1 < profile.size(); ++i)
        if ((profile[i + 1] - profile[i]).norm() < 1e-9) internal_error("repeated profile point");
}

// ---- Outlines and profiles ----------------------------------------------------------

Outline regular_polygon(double circumradius, int sides, double start_angle = 0.0) {
    Outline outline;
    for (int k = 0; k < sides; ++k)
        outline.push_back(circumradius * unit_circle(start_angle + 2 * kPi * k / sides));
    return outline;
}

// Appends the arc around `centre` from angle a0 to a1 (inclusive) in `steps` steps.
void append_arc(std::vector<Vec2d>& points, const Vec2d& centre, double radius, double a0,
                double a1, int steps) {
    for (int k = 0; k <= steps; ++k)
        points.push_back(centre + radius * unit_circle(a0 + (a1 - a0) * k / steps));
}

// Rectangle of `length` (x) by `width` (y) with quarter-circle corners of `radius`
// (< half of either side), centred at the origin.
Outline rounded_rectangle(double length, double width, double radius, int detail) {
    const int steps = std::max(2, detail / 8);
    const double hx = length / 2 - radius, hy = width / 2 - radius;
    Outline outline;
    append_arc(outline, {hx, -hy}, radius, -kPi / 2, 0, steps);
    append_arc(outline, {hx, hy}, radius, 0, kPi / 2, steps);
    append_arc(outline, {-hx, hy}, radius, kPi / 2, kPi, steps);
    append_arc(outline, {-hx, -hy}, radius, kPi, 3 * kPi / 2, steps);
    return outline;
}

// Rectangle with semicircular ends: `length` along x (> width), `width` along y.
// An even step count per end puts a vertex at each end of the x axis (exact length).
Outline stadium(double length, double width, int detail) {
    const int steps = 2 * std::max(2, detail / 4);
    const double c = (length - width) / 2;
    Outline outline;
    append_arc(outline, {c, 0}, width / 2, -kPi / 2, kPi / 2, steps);
    append_arc(outline, {-c, 0}, width / 2, kPi / 2, 3 * kPi / 2, steps);
    return outline;
}

Profile circle_loop(const Vec2d& centre, double radius, int segments) {
    Profile loop;
    for (int k = 0; k < segments; ++k) loop.push_back(centre + radius * unit_circle(2 * kPi * k / segments));
    return loop;
}

// Full profile of a vessel with wall thickness. `outer` runs from the axis at the
// bottom (first segment horizontal, outward) along the outside up to the rim (last
// segment rising). The inside is the outer curve offset inward by `wall`: each outer
// segment's line moved by `wall` to its left, consecutive lines meeting in mitred
// corners. Where a segment is shorter than the offset eats away (next to a sharp
// corner), its offset would run backwards; it is dropped and its neighbours meet
// directly, as in a true offset curve. The rim is flat at the last outer point's height.
Profile vessel_profile(const Profile& outer, double wall) {
    const size_t n = outer.size();
    if (n < 3 || outer[0].x() != 0 || outer[1].y() != outer[0].y() || outer[n - 1].y() <= outer[n - 2].y())
        internal_error("vessel profile must start flat on the axis and rise to the rim");
    struct Line {
        Vec2d point, direction;
    };
    std::vector<Line> lines;
    for (size_t s = 0; s + 1 < n; ++s) {
        const Vec2d direction = (outer[s + 1] - outer[s]).normalized();
        lines.push_back({outer[s] + wall * Vec2d(-direction.y(), direction.x()), direction});
    }
    auto intersect = [](const Line& a, const Line& b) {
        const double cross = a.direction.x() * b.direction.y() - a.direction.y() * b.direction.x();
        if (std::abs(cross) < 1e-12) {
            // Collinear neighbours (a dropped segment between them): the same line.
            if (std::abs((b.point - a.point).x() * a.direction.y() - (b.point - a.point).y() * a.direction.x()) > 1e-9)
                internal_error("vessel wall offset meets a parallel step");
            return b.point;
        }
        const Vec2d d = b.point - a.point;
        const double t = (d.x() * b.direction.y() - d.y() * b.direction.x()) / cross;
        return Vec2d(a.point + t * a.direction);
    };
    const double rim_z = outer[n - 1].y();
    std::vector<Vec2d> inner;
    for (;;) {
        inner.assign(1, {0.0, lines.front().point.y()});  // floor meets the axis
        for (size_t k = 1; k < lines.size(); ++k) inner.push_back(intersect(lines[k - 1], lines[k]));
        const Line& last = lines.back();
        inner.push_back(last.point + (rim_z - last.point.y()) / last.direction.y() * last.direction);
        size_t first_reversed = 0;
        while (first_reversed < lines.size() &&
               (inner[first_reversed + 1] - inner[first_reversed]).dot(lines[first_reversed].direction) > 0)
            ++first_reversed;
        if (first_reversed == lines.size()) break;
        if (first_reversed == 0 || first_reversed + 1 == lines.size() || lines.size() < 3)
            internal_error("vessel wall thicker than its floor or rim segment");
        lines.erase(lines.begin() + long(first_reversed));
    }
    for (size_t i = 1; i < inner.size(); ++i)
        if (inner[i].x() <= 0) internal_error("vessel wall thicker than its radius");
    Profile profile = outer;
    for (size_t i = inner.size(); i-- > 0;) profile.push_back(inner[i]);
    return profile;
}

// Smooth radius through control points (z_k, r_k), z increasing: a cosine blend in
// each interval, so the slope is zero at every control point.
double blended_radius(const std::vector<Vec2d>& controls, double z) {
    for (size_t k = 0; k + 1 < controls.size(); ++k) {
        if (z <= controls[k + 1].x() || k + 2 == controls.size()) {
            const double s = std::clamp((z - controls[k].x()) / (controls[k + 1].x() - controls[k].x()), 0.0, 1.0);
            const double blend = 0.5 - 0.5 * std::cos(kPi * s);
            return controls[k].y() + (controls[k + 1].y() - controls[k].y()) * blend;
        }
    }
    return controls.back().y();
}

}  // namespace

// ---- Primitives ---------------------------------------------------------------------

Mesh make_box(double size_x, double size_y, double size_z) {
    Mesh mesh;
    for (int k = 0; k < 8; ++k)
        mesh.vertices.emplace_back(float((k & 1 ? 0.5 : -0.5) * size_x), float((k & 2 ? 0.5 : -0.5) * size_y),
                                   float((k & 4 ? 0.5 : -0.5) * size_z));
    // Vertex k has bit 0 = +x, bit 1 = +y, bit 2 = +z; two CCW triangles per face.
    const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
        mesh.triangles.emplace_back(f[0], f[1], f[2]);
        mesh.triangles.emplace_back(f[0], f[2], f[3]);
    }
    return mesh;
}

Mesh revolve(const Profile& profile, int segments, double start_angle) {
    const size_t n = profile.size();
    if (n < 3 || profile.front().x() != 0 || profile.back().x() != 0)
        internal_error("revolve profile must start and end on the axis");
    check_profile_points(profile);
    Rows rows(n);
    for (size_t i = 0; i < n; ++i) {
        const Vec2d& p = profile[i];
        if (i == 0 || i + 1 == n) {
            rows[i].push_back({0, 0, p.y()});
            continue;
        }
        if (p.x() <= 0) internal_error("revolve profile touches the axis between its ends");
        for (int j = 0; j < segments; ++j) {
            const Vec2d c = unit_circle(start_angle + 2 * kPi * j / segments);
            rows[i].push_back({p.x() * c.x(), p.x() * c.y(), p.y()});
        }
    }
    return stitch_rows(rows, false, true);
}

Mesh revolve_loop(const Profile& loop, int segments, double sweep) {
    check_profile_points(loop);
    for (const Vec2d& p : loop)
        if (p.x() <= 0) internal_error("revolved loop must stay off the axis");
    const bool full = sweep >= 2 * kPi - 1e-12;
    // Columns for a partial sweep: the same angular step as a full ring, rounded up
    // (the small slack keeps an exact fraction such as π from gaining a column).
    const int columns = full ? segments : std::max(2, int(std::ceil(segments * sweep / (2 * kPi) - 1e-9))) + 1;
    const double step = full ? 2 * kPi / segments : sweep / (columns - 1);
    Rows rows(loop.size());
    for (size_t i = 0; i < loop.size(); ++i)
        for (int j = 0; j < columns; ++j) {
            const Vec2d c = unit_circle(-sweep / 2 + step * j);
            rows[i].push_back({loop[i].x() * c.x(), loop[i].x() * c.y(), loop[i].y()});
        }
    Mesh mesh = stitch_rows(rows, true, full);
    if (full) return mesh;
    // Caps: the start cap faces -θ, which is the loop's own CCW orientation; the end
    // cap is reversed.
    Vec2d centre = Vec2d::Zero();
    for (const Vec2d& p : loop) centre += p;
    centre /= double(loop.size());
    const int n = int(loop.size());
    for (int end = 0; end < 2; ++end) {
        const int column = end == 0 ? 0 : columns - 1;
        const Vec2d c = unit_circle(-sweep / 2 + step * column);
        const int hub = int(mesh.vertices.size());
        mesh.vertices.emplace_back(float(centre.x() * c.x()), float(centre.x() * c.y()), float(centre.y()));
        for (int k = 0; k < n; ++k) {
            const int a = k * columns + column, b = ((k + 1) % n) * columns + column;
            if (end == 0)
                mesh.triangles.emplace_back(hub, a, b);
            else
                mesh.triangles.emplace_back(hub, b, a);
        }
    }
    return mesh;
}

Mesh extrude(const Outline& outline, double thickness) {
    const int n = int(outline.size());
    if (n < 3) internal_error("extruded outline needs at least 3 points");
    Mesh mesh;
    Vec2d centre = Vec2d::Zero();
    for (const Vec2d& p : outline) centre += p;
    centre /= double(n);
    for (int level = 0; level < 2; ++level) {
        const float z = float((level == 0 ? -0.5 : 0.5) * thickness);
        for (const Vec2d& p : outline) mesh.vertices.emplace_back(float(p.x()), float(p.y()), z);
        mesh.vertices.emplace_back(float(centre.x()), float(centre.y()), z);
    }
    const int top = n + 1, bottom_hub = n, top_hub = 2 * n + 1;
    for (int k = 0; k < n; ++k) {
        const int k1 = (k + 1) % n;
        mesh.triangles.emplace_back(k, k1, top + k1);  // side: outward is right of the CCW edge
        mesh.triangles.emplace_back(k, top + k1, top + k);
        mesh.triangles.emplace_back(bottom_hub, k1, k);  // bottom faces -z
        mesh.triangles.emplace_back(top_hub, top + k, top + k1);
    }
    return mesh;
}

Mesh make_superellipsoid(double rx, double ry, double rz, double e_lat, double e_lon, int segments) {
    const int latitudes = std::max(4, segments / 2);
    Rows rows;
    rows.push_back({{0, 0, -rz}});
    for (int k = 1; k < latitudes; ++k) {
        const Vec2d lat = unit_circle(-kPi / 2 + kPi * k / latitudes);
        const double ring = signed_pow(lat.x(), e_lat), z = rz * signed_pow(lat.y(), e_lat);
        std::vector<Vec3d> row;
        for (int j = 0; j < segments; ++j) {
            const Vec2d lon = unit_circle(2 * kPi * j / segments);
            row.push_back({rx * ring * signed_pow(lon.x(), e_lon), ry * ring * signed_pow(lon.y(), e_lon), z});
        }
        rows.push_back(std::move(row));
    }
    rows.push_back({{0, 0, rz}});
    return stitch_rows(rows, false, true);
}

Mesh make_sphere(double radius, int segments) {
    return make_superellipsoid(radius, radius, radius, 1.0, 1.0, segments);
}

Mesh make_cylinder(double radius, double height, int segments) {
    return revolve({{0, -height / 2}, {radius, -height / 2}, {radius, height / 2}, {0, height / 2}}, segments);
}

Mesh make_torus(double major, double minor, double sweep, int segments) {
    return revolve_loop(circle_loop({major, 0}, minor, std::max(8, segments / 2)), segments, sweep);
}

namespace {

// Capsule along z: a cylinder of `length` - 2·radius between two hemispheres.
Mesh make_capsule(double radius, double length, int segments) {
    const int steps = std::max(2, segments / 4);
    const double half = length / 2 - radius;
    Profile profile;
    append_arc(profile, {0, -half}, radius, -kPi / 2, 0, steps);
    append_arc(profile, {0, half}, radius, 0, kPi / 2, steps);
    return revolve(profile, segments);
}

// ---- Families -------------------------------------------------------------------------
// Each builder documents its parameters in procedural.hpp, in params[] order.

// Thin ------------------------------------------------------------------------------

Mesh build_disc(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 6, 15);
    const double thickness = cm(rng, 0.4, 1.5);
    p = pack({diameter, thickness});
    return extrude(regular_polygon(diameter / 2, detail), thickness);
}

Mesh build_ruler(Rng& rng, int, Params& p) {
    const double length = cm(rng, 15, 30);
    const double width = cm(rng, 2, 4);
    const double thickness = cm(rng, 0.2, 0.5);
    p = pack({length, width, thickness});
    return make_box(length, width, thickness);
}

Mesh build_tile(Rng& rng, int, Params& p) {
    const double length = cm(rng, 5, 12);
    const double width = length * rng.uniform(0.6, 1.0);
    const double thickness = cm(rng, 0.3, 0.8);
    p = pack({length, width, thickness});
    return make_box(length, width, thickness);
}

Mesh build_washer(Rng& rng, int detail, Params& p) {
    const double outer = cm(rng, 3, 8);
    const double inner = outer * rng.uniform(0.35, 0.7);
    const double thickness = cm(rng, 0.2, 0.6);
    p = pack({outer, inner, thickness});
    const double ro = outer / 2, ri = inner / 2, h = thickness / 2;
    return revolve_loop({{ri, -h}, {ro, -h}, {ro, h}, {ri, h}}, detail, 2 * kPi);
}

Mesh build_bangle(Rng& rng, int detail, Params& p) {
    const double outer = cm(rng, 6, 10);
    const double tube = cm(rng, 0.4, 1.0);
    p = pack({outer, tube});
    return make_torus((outer - tube) / 2, tube / 2, 2 * kPi, detail);
}

Mesh build_stick(Rng& rng, int detail, Params& p) {
    const double length = cm(rng, 8, 15);
    const double width = cm(rng, 0.8, 2);
    const double thickness = cm(rng, 0.15, 0.4);
    p = pack({length, width, thickness});
    return extrude(stadium(length, width, detail), thickness);
}

Mesh build_comb(Rng& rng, int, Params& p) {
    const double length = cm(rng, 10, 20);
    const double spine = cm(rng, 0.6, 1.2);
    const double thickness = cm(rng, 0.2, 0.4);
    const int teeth = int(rng.uniform_int(12, 30));
    const double tooth_length = cm(rng, 1.0, 2.5);
    const double tooth_width = length / teeth * rng.uniform(0.35, 0.6);
    p = pack({length, spine, thickness, double(teeth), tooth_length, tooth_width});
    // Spine above y = 0, teeth hanging below it and touching its lower face.
    Mesh comb = placed(make_box(length, spine, thickness), at(0, spine / 2, 0));
    const double pitch = length / teeth;
    for (int i = 0; i < teeth; ++i)
        comb.append(placed(make_box(tooth_width, tooth_length, thickness),
                           at(-length / 2 + pitch * (i + 0.5), -tooth_length / 2, 0)));
    return comb;
}

Mesh build_clothespin(Rng& rng, int detail, Params& p) {
    const double length = cm(rng, 6, 10);
    const double width = cm(rng, 0.7, 1.1);
    const double height = cm(rng, 0.35, 0.6);
    const double gap = cm(rng, 0.1, 0.3);
    const double spring_radius = height + gap / 2 + cm(rng, 0.05, 0.15);
    const double spring_offset = length * rng.uniform(0.05, 0.25);
    p = pack({length, width, height, gap, spring_radius, spring_offset});
    // Two jaws stacked along z, held together by a coil (a cylinder around both).
    const double jaw_z = (gap + height) / 2;
    return combine({placed(make_box(length, width, height), at(0, 0, jaw_z)),
                    placed(make_box(length, width, height), at(0, 0, -jaw_z)),
                    placed(make_cylinder(spring_radius, width * 1.15, detail), at(spring_offset, 0, 0) * z_to_y())});
}

// Spherical ---------------------------------------------------------------------------

Mesh build_small_ball(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 2, 4.5);
    p = pack({diameter});
    return make_sphere(diameter / 2, detail);
}

Mesh build_ball(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 5, 12);
    p = pack({diameter});
    return make_sphere(diameter / 2, detail);
}

Mesh build_ellipsoid(Rng& rng, int detail, Params& p) {
    const double rz = cm(rng, 4, 15) / 2;  // the longest semi-axis lies on the poles
    const double rx = rz * rng.uniform(0.5, 0.9);
    const double ry = rx * rng.uniform(0.6, 1.0);
    p = pack({rx, ry, rz});
    return make_superellipsoid(rx, ry, rz, 1.0, 1.0, detail);
}

Mesh build_egg(Rng& rng, int detail, Params& p) {
    const double length = cm(rng, 4, 8);
    const double width = length * rng.uniform(0.7, 0.8);
    const double taper = rng.uniform(0.1, 0.25);
    p = pack({length, width, taper});
    // Meridian r = w/2·sin t·(1 + taper·cos t): blunt at the bottom, narrower on top.
    const int steps = std::max(4, detail / 2);
    Profile profile;
    for (int k = 0; k <= steps; ++k) {
        const Vec2d c = unit_circle(kPi * k / steps);
        const double r = (k == 0 || k == steps) ? 0.0 : width / 2 * c.y() * (1 + taper * c.x());
        profile.push_back({r, -length / 2 * c.x()});
    }
    return revolve(profile, detail);
}

Mesh build_dome(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 4, 12);
    const double height = diameter / 2 * rng.uniform(0.5, 1.0);  // 1 = hemisphere
    const double base = diameter / 2;
    const double radius = (base * base + height * height) / (2 * height);
    p = pack({diameter, height, radius});
    // Spherical cap: a flat base, then the arc from the base rim up to the pole.
    const double centre_z = height - radius;
    const double start = std::asin(std::clamp(-centre_z / radius, -1.0, 1.0));
    Profile profile{{0, 0}};
    const int steps = std::max(3, detail / 4);
    for (int k = 0; k <= steps; ++k) {
        const double angle = start + (kPi / 2 - start) * k / steps;
        const double r = k == steps ? 0.0 : (k == 0 ? base : radius * std::cos(angle));
        const double z = k == 0 ? 0.0 : (k == steps ? height : centre_z + radius * std::sin(angle));
        profile.push_back({r, z});
    }
    return revolve(profile, detail);
}

Mesh build_pebble(Rng& rng, int detail, Params& p) {
    const double rz = cm(rng, 3, 10) / 2;
    const double rx = rz * rng.uniform(0.55, 0.85);
    const double ry = rx * rng.uniform(0.4, 0.8);
    const double e_lat = rng.uniform(0.6, 1.0);
    const double e_lon = rng.uniform(0.6, 1.0);
    p = pack({rx, ry, rz, e_lat, e_lon});
    return make_superellipsoid(rx, ry, rz, e_lat, e_lon, detail);
}

// Cylindrical -------------------------------------------------------------------------

Mesh build_short_can(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 7, 10);
    const double height = diameter * rng.uniform(0.4, 0.9);
    const double bevel = cm(rng, 0.2, 0.4);
    p = pack({diameter, height, bevel});
    const double r = diameter / 2;
    return revolve({{0, 0}, {r - bevel, 0}, {r, bevel}, {r, height - bevel}, {r - bevel, height}, {0, height}},
                   detail);
}

Mesh build_soda_can(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 5.5, 7);
    const double height = cm(rng, 10, 17);
    const double neck = height * rng.uniform(0.06, 0.1);
    p = pack({diameter, height, neck});
    const double r = diameter / 2;
    return revolve({{0, 0}, {0.8 * r, 0}, {r, 0.25 * r}, {r, height - neck}, {0.85 * r, height}, {0, height}},
                   detail);
}

Mesh build_rod(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 0.8, 3);
    const double length = cm(rng, 10, 30);
    p = pack({diameter, length});
    return make_cylinder(diameter / 2, length, detail);
}

Mesh build_tube(Rng& rng, int detail, Params& p) {
    const double outer = cm(rng, 2, 6);
    const double inner = outer * rng.uniform(0.6, 0.85);
    const double length = cm(rng, 6, 25);
    p = pack({outer, inner, length});
    const double ro = outer / 2, ri = inner / 2, h = length / 2;
    return revolve_loop({{ri, -h}, {ro, -h}, {ro, h}, {ri, h}}, detail, 2 * kPi);
}

Mesh build_bottle(Rng& rng, int detail, Params& p) {
    const double height = cm(rng, 15, 30);
    const double diameter = cm(rng, 5, 9);
    const double neck_diameter = cm(rng, 2, 3);
    const double shoulder = height * rng.uniform(0.1, 0.2);
    const double neck_length = height * rng.uniform(0.1, 0.2);
    const double cap = cm(rng, 1.5, 2.5);
    p = pack({height, diameter, neck_diameter, shoulder, neck_length, cap});
    const double r = diameter / 2, rn = neck_diameter / 2, rc = 1.15 * rn, bevel = 0.4 * kCm;
    const double shoulder_z = height - cap - neck_length - shoulder;
    Profile profile{{0, 0}, {r - bevel, 0}, {r, bevel}, {r, shoulder_z}};
    const int steps = std::max(3, detail / 4);
    for (int k = 1; k <= steps; ++k) {
        const double s = double(k) / steps;
        profile.push_back({rn + (r - rn) * 0.5 * (1 + std::cos(kPi * s)), shoulder_z + s * shoulder});
    }
    for (const Vec2d& q : Profile{{rn, height - cap}, {rc, height - cap}, {rc, height}, {0, height}})
        profile.push_back(q);
    return revolve(profile, detail);
}

Mesh build_capsule(Rng& rng, int detail, Params& p) {
    const double length = cm(rng, 4, 20);
    const double diameter = length * rng.uniform(0.15, 0.45);
    p = pack({length, diameter});
    return make_capsule(diameter / 2, length, detail);
}

Mesh build_cone(Rng& rng, int detail, Params& p) {
    const double height = cm(rng, 5, 20);
    const double radius = height * rng.uniform(0.15, 0.4);
    p = pack({height, radius});
    return revolve({{0, 0}, {radius, 0}, {0, height}}, detail);
}

Mesh build_glue_bottle(Rng& rng, int detail, Params& p) {
    const double r = cm(rng, 1.25, 2.25);
    const double body = cm(rng, 6, 11);
    const double cap = cm(rng, 1.5, 3);
    const double nozzle = cm(rng, 1, 2);
    p = pack({r, body, cap, nozzle});
    const double shoulder = 0.4 * kCm, rc = 0.7 * r, rn = 0.35 * r, tip = std::max(0.1 * kCm, 0.12 * r);
    const double cap_top = body + shoulder + cap;
    return revolve({{0, 0}, {r, 0}, {r, body}, {rc, body + shoulder}, {rc, cap_top}, {rn, cap_top},
                    {tip, cap_top + nozzle}, {0, cap_top + nozzle}},
                   detail);
}

Mesh build_pen(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 0.8, 1.4);
    const double length = cm(rng, 12, 16);
    const double tip = cm(rng, 1.5, 2.5);
    const double clip = cm(rng, 3.5, 5.5);
    p = pack({diameter, length, tip, clip});
    const double r = diameter / 2;
    const Mesh body = revolve({{0, 0}, {r, 0}, {r, length - tip}, {0.2 * r, length}, {0, length}}, detail);
    // The clip's inner face sits 1 mm inside the barrel so it stays attached all along.
    const double clip_thickness = 0.25 * kCm;
    const Mesh clip_bar = placed(make_box(clip_thickness, 0.4 * kCm, clip),
                                 at(r - 0.1 * kCm + clip_thickness / 2, 0, 0.5 * kCm + clip / 2));
    return combine({body, clip_bar});
}

// Polyhedral --------------------------------------------------------------------------

Mesh build_cube(Rng& rng, int, Params& p) {
    const double edge = cm(rng, 3, 10);
    p = pack({edge});
    return make_box(edge, edge, edge);
}

Mesh build_bar(Rng& rng, int, Params& p) {
    const double length = cm(rng, 10, 30);
    const double width = cm(rng, 1, 4);
    const double height = cm(rng, 1, 4);
    p = pack({length, width, height});
    return make_box(length, width, height);
}

Mesh build_flat_block(Rng& rng, int, Params& p) {
    const double length = cm(rng, 8, 18);
    const double width = length * rng.uniform(0.4, 0.8);
    const double height = cm(rng, 1, 3);
    p = pack({length, width, height});
    return make_box(length, width, height);
}

Mesh build_hex_prism(Rng& rng, int, Params& p) {
    const double diameter = cm(rng, 1.5, 5);
    const double length = rng.uniform(std::max(3 * kCm, diameter), 15 * kCm);
    p = pack({diameter, length});
    return extrude(regular_polygon(diameter / 2, 6), length);
}

Mesh build_triangular_prism(Rng& rng, int, Params& p) {
    const double side = cm(rng, 3, 8);
    const double length = cm(rng, 8, 25);
    p = pack({side, length});
    return extrude(regular_polygon(side / std::sqrt(3.0), 3, kPi / 2), length);
}

Mesh build_square_frustum(Rng& rng, int, Params& p) {
    const double base = cm(rng, 4, 12);
    const double ratio = rng.uniform(0.15, 0.6);
    const double height = base * rng.uniform(0.4, 0.9);
    p = pack({base, ratio, height});
    // Four segments starting at 45°: a square with sides along x and y.
    const double corner = base / std::sqrt(2.0);
    return revolve({{0, 0}, {corner, 0}, {ratio * corner, height}, {0, height}}, 4, kPi / 4);
}

Mesh build_wedge(Rng& rng, int, Params& p) {
    const double length = cm(rng, 6, 15);
    const double height = length * rng.uniform(0.2, 0.4);
    const double tip = rng.uniform(0.05, 0.2);
    const double width = cm(rng, 2, 5);
    p = pack({length, height, tip, width});
    return extrude({{0, 0}, {length, 0}, {length, height}, {0, tip * height}}, width);
}

Mesh build_l_bracket(Rng& rng, int, Params& p) {
    const double long_leg = cm(rng, 5, 15);
    const double short_leg = long_leg * rng.uniform(0.4, 1.0);
    const double width = cm(rng, 1.5, 4);
    const double thickness = cm(rng, 0.3, 0.8);
    p = pack({long_leg, short_leg, width, thickness});
    // Horizontal leg along x and a vertical leg standing on its end (touching faces).
    return combine({placed(make_box(long_leg, width, thickness), at(long_leg / 2, 0, thickness / 2)),
                    placed(make_box(thickness, width, short_leg - thickness),
                           at(thickness / 2, 0, thickness + (short_leg - thickness) / 2))});
}

Mesh build_u_channel(Rng& rng, int, Params& p) {
    const double length = cm(rng, 8, 25);
    const double width = cm(rng, 2, 6);
    const double height = cm(rng, 1.5, 5);
    const double wall = cm(rng, 0.2, 0.5);
    p = pack({length, width, height, wall});
    const double side_x = (width - wall) / 2, side_h = height - wall;
    return combine({placed(make_box(width, length, wall), at(0, 0, wall / 2)),
                    placed(make_box(wall, length, side_h), at(-side_x, 0, wall + side_h / 2)),
                    placed(make_box(wall, length, side_h), at(side_x, 0, wall + side_h / 2))});
}

// Bulky -------------------------------------------------------------------------------

Mesh build_milk_carton(Rng& rng, int, Params& p) {
    const double side = cm(rng, 6, 9.5);
    const double body = cm(rng, 14, 22);
    const double gable = side * rng.uniform(0.25, 0.4);
    const double fin = cm(rng, 0.6, 1.2);
    p = pack({side, body, gable, fin});
    const double fin_thickness = 0.3 * kCm;
    // Body and gable roof are one convex pentagonal prism (no internal face); the fin's
    // lower edge sits where the gable is exactly as wide as the fin.
    const double fin_depth = fin_thickness / 2 * gable / (side / 2);
    const double h = side / 2;
    const Mesh carton = extrude({{-h, 0}, {h, 0}, {h, body}, {0, body + gable}, {-h, body}}, side);
    return combine({placed(carton, xy_to_xz()), placed(make_box(fin_thickness, side, fin + fin_depth),
                                                       at(0, 0, body + gable + (fin - fin_depth) / 2))});
}

Mesh build_large_box(Rng& rng, int, Params& p) {
    const double length = cm(rng, 15, 30);
    const double width = cm(rng, 8, 14);
    const double height = cm(rng, 5, 14);
    p = pack({length, width, height});
    return make_box(length, width, height);
}

Mesh build_soap_bar(Rng& rng, int detail, Params& p) {
    const double rz = cm(rng, 7, 12) / 2;
    const double rx = rz * rng.uniform(0.5, 0.75);
    const double ry = cm(rng, 1, 2);
    const double e_lat = rng.uniform(0.2, 0.45);
    const double e_lon = rng.uniform(0.2, 0.45);
    p = pack({rx, ry, rz, e_lat, e_lon});
    return make_superellipsoid(rx, ry, rz, e_lat, e_lon, detail);
}

Mesh build_donut(Rng& rng, int detail, Params& p) {
    const double outer = cm(rng, 6, 12);
    const double tube = outer / 2 * rng.uniform(0.25, 0.4);
    p = pack({outer, tube});
    return make_torus(outer / 2 - tube, tube, 2 * kPi, detail);
}

Mesh build_bowl(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 10, 20);
    const double height = diameter * rng.uniform(0.3, 0.5);
    const double wall = cm(rng, 0.3, 0.6);
    const double foot = diameter / 2 * rng.uniform(0.3, 0.5);
    p = pack({diameter, height, wall, foot});
    // Outside: a flat foot, then a quarter ellipse up to a vertical rim.
    const double r = diameter / 2;
    Profile outer{{0, 0}};
    const int steps = std::max(3, detail / 4);
    for (int k = 0; k <= steps; ++k) {
        const Vec2d c = unit_circle(kPi / 2 * k / steps);
        outer.push_back({foot + (r - foot) * c.y(), height - height * c.x()});
    }
    return revolve(vessel_profile(outer, wall), detail);
}

Mesh build_mug(Rng& rng, int detail, Params& p) {
    const double diameter = cm(rng, 7, 9.5);
    const double height = cm(rng, 8, 11);
    const double wall = cm(rng, 0.3, 0.5);
    const double bevel = wall * rng.uniform(1.0, 1.5);
    const double handle = height * rng.uniform(0.25, 0.35);
    const double handle_tube = cm(rng, 0.4, 0.6);
    p = pack({diameter, height, wall, bevel, handle, handle_tube});
    const double r = diameter / 2;
    const Mesh body = revolve(vessel_profile({{0, 0}, {r - bevel, 0}, {r, bevel}, {r, height}}, wall), detail);
    // Half a torus in the xz plane; its flat end caps lie at x = r - wall/2, inside the wall.
    const Mesh arc = make_torus(handle, handle_tube, kPi, detail);
    return combine({body, placed(arc, at(r - wall / 2, 0, height / 2) * xy_to_xz())});
}

Mesh build_cup(Rng& rng, int detail, Params& p) {
    const double top = cm(rng, 6, 9);
    const double bottom = top * rng.uniform(0.6, 0.8);
    const double height = cm(rng, 8, 12);
    const double wall = cm(rng, 0.15, 0.3);
    p = pack({top, bottom, height, wall});
    return revolve(vessel_profile({{0, 0}, {bottom / 2, 0}, {top / 2, height}}, wall), detail);
}

Mesh build_vase(Rng& rng, int detail, Params& p) {
    const double height = cm(rng, 15, 30);
    const double belly = height * rng.uniform(0.15, 0.28);
    const double base = belly * rng.uniform(0.55, 0.8);
    const double belly_z = height * rng.uniform(0.3, 0.45);
    const double neck = std::max(belly * rng.uniform(0.35, 0.6), 1.3 * kCm);
    const double neck_z = height * rng.uniform(0.75, 0.85);
    const double lip = neck * rng.uniform(1.1, 1.4);
    const double wall = cm(rng, 0.3, 0.5);
    p = pack({height, belly, base, belly_z, neck, neck_z, lip, wall});
    const std::vector<Vec2d> controls{{0, base}, {belly_z, belly}, {neck_z, neck}, {height, lip}};
    Profile outer{{0, 0}};
    const int steps = std::max(6, detail / 2);
    for (int k = 0; k <= steps; ++k) {
        const double z = height * k / steps;
        outer.push_back({blended_radius(controls, z), z});
    }
    return revolve(vessel_profile(outer, wall), detail);
}

Mesh build_bucket(Rng& rng, int detail, Params& p) {
    const double top = cm(rng, 10, 20);
    const double bottom = top * rng.uniform(0.75, 0.9);
    const double height = top * rng.uniform(0.6, 0.85);
    const double wall = cm(rng, 0.3, 0.5);
    const double handle_tube = cm(rng, 0.25, 0.4);
    p = pack({top, bottom, height, wall, handle_tube});
    const Mesh body = revolve(vessel_profile({{0, 0}, {bottom / 2, 0}, {top / 2, height}}, wall), detail);
    // Half a torus arching over the opening, its ends resting in the rim.
    const Mesh arc = make_torus(top / 2 - wall / 2, handle_tube, kPi, detail);
    const Eigen::Affine3d over_top = rotation(-kPi / 2, Vec3d::UnitY()) * xy_to_xz();
    return combine({body, placed(arc, at(0, 0, height - handle_tube) * over_top)});
}

// Tools (built along +x, lying flat unless noted) ----------------------------------

Mesh build_hammer(Rng& rng, int detail, Params& p) {
    const double length = cm(rng, 20, 30);
    const double handle = cm(rng, 2.2, 3.2);
    const double head = cm(rng, 8, 12);
    const double side = cm(rng, 2, 3);
    const double face = cm(rng, 0.8, 1.5);
    p = pack({length, handle, head, side, face});
    // Handle from x = 0 to the head's face and a round striking face on one end of the
    // head, both touching the head without overlap, so volume and centroid stay exact.
    const double handle_length = length - side;
    return combine({placed(make_cylinder(handle / 2, handle_length, detail), at(handle_length / 2, 0, 0) * z_to_x()),
                    placed(make_box(side, head, side), at(length - side / 2, 0, 0)),
                    placed(make_cylinder(0.45 * side, face, detail), at(length - side / 2, (head + face) / 2, 0) * z_to_y())});
}

Mesh build_screwdriver(Rng& rng, int detail, Params& p) {
    const double handle = cm(rng, 2, 3.5);
    const double handle_length = cm(rng, 7, 11);
    const double shaft = cm(rng, 0.3, 0.8);
    const double shaft_length = cm(rng, 5, 15);
    const double tip = cm(rng, 0.8, 1.5);
    p = pack({handle, handle_length, shaft, shaft_length, tip});
    // Along z: rounded handle, a shaft reaching 1 cm into it, a flat blade on the shaft end.
    const double rs = shaft / 2, inset = 1 * kCm;
    const Mesh blade = extrude({{-rs, 0}, {rs, 0}, {1.1 * rs, tip}, {-1.1 * rs, tip}}, 0.7 * rs);
    return combine({placed(make_capsule(handle / 2, handle_length, detail), at(0, 0, handle_length / 2)),
                    placed(make_cylinder(rs, shaft_length + inset, detail),
                           at(0, 0, handle_length + (shaft_length - inset) / 2)),
                    placed(blade, at(0, 0, handle_length + shaft_length) * xy_to_xz())});
}

Mesh build_pliers(Rng& rng, int detail, Params& p) {
    const double handle_length = cm(rng, 8, 14);
    const double width = cm(rng, 1.0, 1.6);
    const double thickness = cm(rng, 0.8, 1.2);
    const double angle = rng.uniform(6.0, 14.0) * kPi / 180;
    const double jaw = cm(rng, 3, 6);
    const double pivot = cm(rng, 0.9, 1.3);
    p = pack({handle_length, width, thickness, angle, jaw, pivot});
    // Two handles spreading from the pivot at ±angle, closed jaws tapering towards -x.
    const Mesh bar = placed(make_box(handle_length, width, thickness), at(handle_length / 2, 0, 0));
    const double jaw_root = 0.8 * pivot, jaw_tip = 0.2 * kCm;
    return combine({placed(bar, rotation(angle, Vec3d::UnitZ())), placed(bar, rotation(-angle, Vec3d::UnitZ())),
                    make_cylinder(pivot, 1.25 * thickness, detail),
                    extrude({{0, -jaw_root}, {0, jaw_root}, {-jaw, jaw_tip}, {-jaw, -jaw_tip}}, thickness)});
}

Mesh build_wrench(Rng& rng, int detail, Params& p) {
    const double bar = cm(rng, 10, 20);
    const double width = cm(rng, 1.2, 2.2);
    const double thickness = cm(rng, 0.5, 0.8);
    const double gap = cm(rng, 0.8, 2.0);
    const double jaw_width = cm(rng, 0.5, 0.8);
    const double jaw_length = cm(rng, 1.0, 1.6);
    const double head_base = cm(rng, 0.6, 1.0);
    const double ring = width * rng.uniform(0.75, 0.95);
    p = pack({bar, width, thickness, gap, jaw_width, jaw_length, head_base, ring});
    // Combination wrench: open end (a base and two jaws around the gap) at +x, ring at -x.
    const double head_width = gap + 2 * jaw_width, overlap = 0.5 * kCm;
    const double jaw_x = bar / 2 + head_base + jaw_length / 2, jaw_y = (gap + jaw_width) / 2;
    const double tube = 0.6 * thickness;
    return combine({make_box(bar, width, thickness),
                    placed(make_box(head_base + overlap, head_width, thickness),
                           at(bar / 2 + (head_base - overlap) / 2, 0, 0)),
                    placed(make_box(jaw_length, jaw_width, thickness), at(jaw_x, jaw_y, 0)),
                    placed(make_box(jaw_length, jaw_width, thickness), at(jaw_x, -jaw_y, 0)),
                    placed(make_torus(ring, tube, 2 * kPi, detail), at(-bar / 2 - ring + tube, 0, 0))});
}

Mesh build_spatula(Rng& rng, int detail, Params& p) {
    const double handle_length = cm(rng, 10, 16);
    const double handle_width = cm(rng, 1.5, 2.5);
    const double handle_thickness = cm(rng, 0.8, 1.5);
    const double blade_length = cm(rng, 7, 11);
    const double blade_width = cm(rng, 5, 9);
    const double blade_thickness = cm(rng, 0.2, 0.4);
    const double corner = blade_width * rng.uniform(0.1, 0.3);
    p = pack({handle_length, handle_width, handle_thickness, blade_length, blade_width, blade_thickness, corner});
    const double overlap = 0.5 * kCm;
    return combine({placed(make_box(handle_length, handle_width, handle_thickness), at(handle_length / 2, 0, 0)),
                    placed(extrude(rounded_rectangle(blade_length, blade_width, corner, detail), blade_thickness),
                           at(handle_length - overlap + blade_length / 2, 0, 0))});
}

Mesh build_spoon(Rng& rng, int detail, Params& p) {
    const double handle_length = cm(rng, 8, 14);
    const double handle_width = cm(rng, 1, 1.8);
    const double handle_thickness = cm(rng, 0.25, 0.4);
    const double bowl_length = cm(rng, 2, 3.5);
    const double bowl_width = bowl_length * rng.uniform(0.55, 0.75);
    const double bowl_thickness = cm(rng, 0.4, 0.8);
    p = pack({handle_length, handle_width, handle_thickness, bowl_length, bowl_width, bowl_thickness});
    // The bowl is a flat ellipsoid whose long (polar) axis is turned onto x.
    const Mesh bowl = make_superellipsoid(bowl_thickness, bowl_width, bowl_length, 1.0, 1.0, detail);
    return combine({placed(extrude(stadium(handle_length, handle_width, detail), handle_thickness),
                           at(handle_length / 2, 0, 0)),
                    placed(bowl, at(handle_length + 0.8 * bowl_length, 0, 0) * z_to_x())});
}

Mesh build_knife(Rng& rng, int detail, Params& p) {
    const double handle_length = cm(rng, 8, 12);
    const double handle_width = cm(rng, 1.5, 2.5);
    const double handle_thickness = cm(rng, 1, 1.6);
    const double blade_length = cm(rng, 8, 17);
    const double blade_height = cm(rng, 1.8, 3.5);
    const double blade_thickness = cm(rng, 0.15, 0.25);
    p = pack({handle_length, handle_width, handle_thickness, blade_length, blade_height, blade_thickness});
    // Blade: straight edge, then a quarter-ellipse belly rising to the tip on the spine.
    const double h = blade_height / 2, belly_start = 0.7 * blade_length;
    Outline blade{{0, -h}};
    const int steps = std::max(3, detail / 4);
    for (int k = 0; k < steps; ++k) {
        const Vec2d c = unit_circle(kPi / 2 * k / steps);
        blade.push_back({belly_start + (blade_length - belly_start) * c.y(), h - 2 * h * c.x()});
    }
    blade.push_back({blade_length, h});
    blade.push_back({0, h});
    const double overlap = 0.5 * kCm;
    return combine({placed(extrude(stadium(handle_length, handle_width, detail), handle_thickness),
                           at(handle_length / 2, 0, 0)),
                    placed(extrude(blade, blade_thickness), at(handle_length - overlap, 0, 0))});
}

Mesh build_allen_key(Rng& rng, int, Params& p) {
    const double long_leg = cm(rng, 5, 15);
    const double short_leg = long_leg * rng.uniform(0.2, 0.35);
    const double across_flats = cm(rng, 0.3, 0.8);
    p = pack({long_leg, short_leg, across_flats});
    // Two hexagonal bars meeting at a right angle at the x = 0 end.
    const Outline hexagon = regular_polygon(across_flats / std::sqrt(3.0), 6);
    const double corner = across_flats / std::sqrt(3.0), half_flat = across_flats / 2;
    const double short_span = short_leg + half_flat;
    return combine({placed(extrude(hexagon, long_leg), at(long_leg / 2, 0, 0) * z_to_x()),
                    placed(extrude(hexagon, short_span), at(corner, short_leg - short_span / 2, 0) * z_to_y())});
}

struct FamilySpec {
    FamilyInfo info;
    BuildFn build;
};

using C = ShapeCategory;
const FamilySpec kFamilies[kFamilyCount] = {
    {{0, "disc", C::kThin, 0.06f, 0.15f}, build_disc},
    {{1, "ruler", C::kThin, 0.15f, 0.30f}, build_ruler},
    {{2, "tile", C::kThin, 0.05f, 0.12f}, build_tile},
    {{3, "washer", C::kThin, 0.03f, 0.08f}, build_washer},
    {{4, "bangle", C::kThin, 0.06f, 0.10f}, build_bangle},
    {{5, "stick", C::kThin, 0.08f, 0.15f}, build_stick},
    {{6, "comb", C::kThin, 0.10f, 0.20f}, build_comb},
    {{7, "clothespin", C::kThin, 0.06f, 0.10f}, build_clothespin},
    {{8, "small_ball", C::kSpherical, 0.02f, 0.045f}, build_small_ball},
    {{9, "ball", C::kSpherical, 0.05f, 0.12f}, build_ball},
    {{10, "ellipsoid", C::kSpherical, 0.04f, 0.15f}, build_ellipsoid},
    {{11, "egg", C::kSpherical, 0.04f, 0.08f}, build_egg},
    {{12, "dome", C::kSpherical, 0.04f, 0.12f}, build_dome},
    {{13, "pebble", C::kSpherical, 0.03f, 0.10f}, build_pebble},
    {{14, "short_can", C::kCylindrical, 0.07f, 0.10f}, build_short_can},
    {{15, "soda_can", C::kCylindrical, 0.10f, 0.17f}, build_soda_can},
    {{16, "rod", C::kCylindrical, 0.10f, 0.30f}, build_rod},
    {{17, "tube", C::kCylindrical, 0.06f, 0.25f}, build_tube},
    {{18, "bottle", C::kCylindrical, 0.15f, 0.30f}, build_bottle},
    {{19, "capsule", C::kCylindrical, 0.04f, 0.20f}, build_capsule},
    {{20, "cone", C::kCylindrical, 0.05f, 0.20f}, build_cone},
    {{21, "glue_bottle", C::kCylindrical, 0.08f, 0.17f}, build_glue_bottle},
    {{22, "pen", C::kCylindrical, 0.12f, 0.16f}, build_pen},
    {{23, "cube", C::kPolyhedral, 0.03f, 0.10f}, build_cube},
    {{24, "bar", C::kPolyhedral, 0.10f, 0.30f}, build_bar},
    {{25, "flat_block", C::kPolyhedral, 0.08f, 0.18f}, build_flat_block},
    {{26, "hex_prism", C::kPolyhedral, 0.03f, 0.15f}, build_hex_prism},
    {{27, "triangular_prism", C::kPolyhedral, 0.08f, 0.25f}, build_triangular_prism},
    {{28, "square_frustum", C::kPolyhedral, 0.04f, 0.12f}, build_square_frustum},
    {{29, "wedge", C::kPolyhedral, 0.06f, 0.15f}, build_wedge},
    {{30, "l_bracket", C::kPolyhedral, 0.05f, 0.15f}, build_l_bracket},
    {{31, "u_channel", C::kPolyhedral, 0.08f, 0.25f}, build_u_channel},
    {{32, "milk_carton", C::kBulky, 0.15f, 0.27f}, build_milk_carton},
    {{33, "large_box", C::kBulky, 0.15f, 0.30f}, build_large_box},
    {{34, "soap_bar", C::kBulky, 0.07f, 0.12f}, build_soap_bar},
    {{35, "donut", C::kBulky, 0.06f, 0.12f}, build_donut},
    {{36, "bowl", C::kBulky, 0.10f, 0.20f}, build_bowl},
    {{37, "mug", C::kBulky, 0.08f, 0.14f}, build_mug},
    {{38, "cup", C::kBulky, 0.08f, 0.12f}, build_cup},
    {{39, "vase", C::kBulky, 0.15f, 0.30f}, build_vase},
    {{40, "bucket", C::kBulky, 0.10f, 0.27f}, build_bucket},
    {{41, "hammer", C::kTool, 0.20f, 0.30f}, build_hammer},
    {{42, "screwdriver", C::kTool, 0.12f, 0.28f}, build_screwdriver},
    {{43, "pliers", C::kTool, 0.10f, 0.21f}, build_pliers},
    {{44, "wrench", C::kTool, 0.13f, 0.27f}, build_wrench},
    {{45, "spatula", C::kTool, 0.16f, 0.27f}, build_spatula},
    {{46, "spoon", C::kTool, 0.11f, 0.21f}, build_spoon},
    {{47, "knife", C::kTool, 0.15f, 0.29f}, build_knife},
    {{48, "allen_key", C::kTool, 0.05f, 0.15f}, build_allen_key},
    {{49, "random_convex", C::kRandom, 0.03f, 0.20f}, build_random_convex},
};

}  // namespace

const FamilyInfo& family_info(int32_t family_id) {
    check_range("family_id", family_id, int32_t(0), kFamilyCount - 1);
    return kFamilies[family_id].info;
}

ProceduralObject make_procedural_object(int32_t family_id, Rng& rng, int32_t detail) {
    check_range("family_id", family_id, int32_t(0), kFamilyCount - 1);
    check_range("detail", detail, kMinDetail, kMaxDetail);
    // An even segment count puts vertices at both ends of every circle's x diameter, so
    // diameters (and the family size ranges built on them) are exact at any detail.
    const int segments = detail + detail % 2;
    ProceduralObject object;
    object.family_id = family_id;
    object.params = {};
    object.mesh = kFamilies[family_id].build(rng, segments, object.params);
    object.mesh.transform(Eigen::Affine3d(Eigen::Translation3d(-object.mesh.volume_centroid())));
    return object;
}

}  // namespace sgg::detail
