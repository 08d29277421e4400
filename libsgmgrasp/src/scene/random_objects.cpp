#include "scene/random_objects.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "core/error.hpp"
#include "scene/procedural.hpp"

namespace sgg::detail {

namespace {

constexpr double kMinSizeM = 0.03, kMaxSizeM = 0.20;  // largest extent of the union
constexpr int kMinPieces = 2, kMaxPieces = 6;
constexpr int kMinHullPoints = 8, kMaxHullPoints = 20;

struct HullFace {
    int v[3];
    Vec3d normal;  // unit, outward
    double offset; // normal . any vertex
};

HullFace hull_face(const std::vector<Vec3d>& p, int a, int b, int c) {
    HullFace f{{a, b, c}, (p[size_t(b)] - p[size_t(a)]).cross(p[size_t(c)] - p[size_t(a)]), 0.0};
    f.normal.normalize();
    f.offset = f.normal.dot(p[size_t(a)]);
    return f;
}

// A unit vector uniform on the sphere: a normalised standard normal triple.
Vec3d random_direction(Rng& rng) {
    for (;;) {
        const double x = rng.normal();
        const double y = rng.normal();
        const double z = rng.normal();
        const Vec3d d(x, y, z);
        if (d.norm() > 1e-6) return d.normalized();
    }
}

Vec3d vertex_mean(const Mesh& m) {
    Vec3d sum = Vec3d::Zero();
    for (const auto& v : m.vertices) sum += v.cast<double>();
    return sum / double(m.vertices.size());
}

}  // namespace

Mesh convex_hull(const std::vector<Vec3d>& p) {
    // Incremental hull (O(n^2), for a few dozen points): start from a tetrahedron of
    // far-apart points, then add each point outside the hull by replacing the faces it
    // sees with a fan from the point to their horizon. Keeping every face's edge
    // directions makes the result consistently outward-oriented and closed.
    if (p.size() < 4) throw Error(kInternal, "convex_hull: needs at least 4 points");
    Eigen::AlignedBox3d box;
    for (const Vec3d& q : p) box.extend(q);
    const double eps = 1e-9 * std::max(box.diagonal().norm(), 1e-300);
    auto farthest = [&](auto distance) {
        size_t best = 0;
        for (size_t i = 1; i < p.size(); ++i)
            if (distance(p[i]) > distance(p[best])) best = i;
        return int(best);
    };
    const int i0 = 0;
    const int i1 = farthest([&](const Vec3d& q) { return (q - p[0]).norm(); });
    const Vec3d axis = (p[size_t(i1)] - p[0]).normalized();
    const int i2 = farthest([&](const Vec3d& q) { return (q - p[0]).cross(axis).norm(); });
    const Vec3d plane_normal = axis.cross(p[size_t(i2)] - p[0]).normalized();
    const int i3 = farthest([&](const Vec3d& q) { return std::abs(plane_normal.dot(q - p[0])); });
    if (!((p[size_t(i1)] - p[0]).norm() > eps) || !((p[size_t(i2)] - p[0]).cross(axis).norm() > eps) ||
        !(std::abs(plane_normal.dot(p[size_t(i3)] - p[0])) > eps))
        throw Error(kInternal, "convex_hull: the points span no volume");

    const Vec3d inside = (p[size_t(i0)] + p[size_t(i1)] + p[size_t(i2)] + p[size_t(i3)]) / 4.0;
    std::vector<HullFace> faces;
    const int tetra[4][3] = {{i0, i1, i2}, {i0, i3, i1}, {i1, i3, i2}, {i2, i3, i0}};
    for (const auto& t : tetra) {
        HullFace f = hull_face(p, t[0], t[1], t[2]);
        if (f.normal.dot(inside) > f.offset) f = hull_face(p, t[0], t[2], t[1]);
        faces.push_back(f);
    }
    for (int i = 0; i < int(p.size()); ++i) {
        if (i == i0 || i == i1 || i == i2 || i == i3) continue;
        const Vec3d& q = p[size_t(i)];
        std::vector<HullFace> kept, seen;          // the faces q does not see, and those it sees
        std::set<std::pair<int, int>> seen_edges;  // directed edges of the faces q sees
        for (const HullFace& f : faces) {
            if (!(f.normal.dot(q) - f.offset > eps)) {
                kept.push_back(f);
                continue;
            }
            seen.push_back(f);
            for (int k = 0; k < 3; ++k) seen_edges.insert({f.v[k], f.v[(k + 1) % 3]});
        }
        if (seen.empty()) continue;  // inside the hull so far
        for (const HullFace& f : seen)   // the horizon: edges whose other face q does not see
            for (int k = 0; k < 3; ++k) {
                const int a = f.v[k], b = f.v[(k + 1) % 3];
                if (!seen_edges.count({b, a})) kept.push_back(hull_face(p, a, b, i));
            }
        faces = std::move(kept);
    }

    // Only the points on the hull become vertices, in their input order.
    std::vector<int> index(p.size(), -1);
    for (const HullFace& f : faces)
        for (int v : f.v) index[size_t(v)] = 0;
    Mesh mesh;
    for (size_t i = 0; i < p.size(); ++i)
        if (index[i] == 0) {
            index[i] = int(mesh.vertices.size());
            mesh.vertices.push_back(p[i].cast<float>());
        }
    for (const HullFace& f : faces)
        mesh.triangles.emplace_back(index[size_t(f.v[0])], index[size_t(f.v[1])], index[size_t(f.v[2])]);
    return mesh;
}

Mesh build_random_convex(Rng& rng, int detail, std::array<float, 8>& params) {
    const double size = rng.uniform(kMinSizeM, kMaxSizeM);
    const int pieces = int(rng.uniform_int(kMinPieces, kMaxPieces));
    // Curved pieces at three quarters of the detail keep six of them under 4000 triangles.
    const int segments = std::max(kMinDetail, (detail * 3 / 4) & ~1);
    int faceted = 0, rounded = 0, boxes = 0;
    Mesh all;
    std::vector<Mesh> placed_pieces;
    std::vector<Vec3d> centres;  // a point inside each placed piece
    for (int i = 0; i < pieces; ++i) {
        // Semi-axes in units of the first piece's largest one: sizes and aspect ratios vary.
        const double major = i == 0 ? 1.0 : rng.uniform(0.35, 1.0);
        const double second = major * rng.uniform(0.25, 1.0);
        const double third = major * rng.uniform(0.25, 1.0);
        const int kind = int(rng.uniform_int(0, 2));
        Mesh piece;
        if (kind == 0) {
            ++faceted;
            const int count = int(rng.uniform_int(kMinHullPoints, kMaxHullPoints));
            std::vector<Vec3d> points;
            for (int k = 0; k < count; ++k)
                points.push_back(random_direction(rng).cwiseProduct(Vec3d(major, second, third)));
            piece = convex_hull(points);
            piece.transform(Eigen::Affine3d(Eigen::Translation3d(-vertex_mean(piece))));
        } else if (kind == 1) {
            ++rounded;
            const double e_lat = rng.uniform(0.3, 1.0);  // 1: ellipsoid; smaller: boxier, still convex
            const double e_lon = rng.uniform(0.3, 1.0);
            piece = make_superellipsoid(major, second, third, e_lat, e_lon, segments);
        } else {
            ++boxes;
            piece = make_box(2 * major, 2 * second, 2 * third);
        }
        // The piece's centre (inside it) goes to a point inside an earlier piece: between
        // that piece's centre and one of its vertices, so the two overlap.
        Vec3d centre = Vec3d::Zero();
        if (i > 0) {
            const size_t parent = size_t(rng.uniform_int(0, i - 1));
            const Mesh& m = placed_pieces[parent];
            const size_t v = size_t(rng.uniform_int(0, int64_t(m.vertices.size()) - 1));
            const double t = rng.uniform(0.3, 0.9);
            centre = centres[parent] + t * (m.vertices[v].cast<double>() - centres[parent]);
        }
        const Eigen::Quaterniond rotation = uniform_rotation(rng);
        Eigen::Affine3d pose = Eigen::Translation3d(centre) * rotation;
        piece.transform(pose);
        centres.push_back(centre);
        placed_pieces.push_back(piece);
        all.append(piece);
    }
    const double extent = double(all.bounds().sizes().maxCoeff());
    Eigen::Affine3d to_size = Eigen::Affine3d::Identity();
    to_size.scale(size / extent);
    all.transform(to_size);
    params = {float(size), float(pieces), float(faceted), float(rounded), float(boxes), 0, 0, 0};
    return all;
}

}  // namespace sgg::detail
