#include "annotate/annotate_contacts.hpp"

#include <algorithm>
#include <cmath>

#include "core/rng.hpp"

namespace sgg::detail {

namespace {

// Edges bending more than this are modelled features (box edges, rims), not the facets
// of a tessellated curved surface, so they do not widen the normal tolerance.
constexpr double kCreaseAngle = 30.0 * kDegToRad;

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

}  // namespace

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

}  // namespace sgg::detail
