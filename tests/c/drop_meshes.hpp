// Multi-part meshes with the features that broke the drop's penetration test:
// convex parts that touch along coincident faces (with and without shared
// vertices), partial coincident faces with T-junctions, overlapping parts, coplanar faces
// of the same orientation, and concave unions. Each part is a closed, outward box or
// cylinder; the parts are appended into one mesh, as a loader returns a multi-part file.
// Used by the physics tests and by benchmarks/bench_drop.cpp, which writes them as OBJ
// files and loads them through the library's loader.
#pragma once

#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "core/mesh.hpp"
#include "scene/procedural.hpp"

namespace sgg::drop_meshes {

using detail::Mesh;
using detail::Vec3d;

// Box of full extents `size` whose minimum corner is at `lo` (metres).
inline Mesh box_from(const Vec3d& lo, const Vec3d& size) {
    Mesh m = detail::make_box(size.x(), size.y(), size.z());
    m.transform(Eigen::Affine3d(Eigen::Translation3d(lo + 0.5 * size)));
    return m;
}

inline Mesh cylinder_x(double radius, double length, const Vec3d& centre) {
    Mesh m = detail::make_cylinder(radius, length, 24);
    m.transform(Eigen::Affine3d(Eigen::Translation3d(centre) * Eigen::AngleAxisd(M_PI / 2, Vec3d::UnitY())));
    return m;
}

inline Mesh join(std::initializer_list<Mesh> parts) {
    Mesh m;
    for (const Mesh& p : parts) m.append(p);
    return m;
}

// (name, mesh) pairs, in metres.
inline std::vector<std::pair<std::string, Mesh>> multipart_meshes() {
    std::vector<std::pair<std::string, Mesh>> out;
    // Two 4 cm cubes sharing one whole face (coincident vertices too).
    out.emplace_back("touching_cubes", join({box_from({-0.04, -0.02, -0.02}, {0.04, 0.04, 0.04}),
                                             box_from({0.0, -0.02, -0.02}, {0.04, 0.04, 0.04})}));
    // A 4 cm and a 2.5 cm cube touching on part of a face (T-junctions, no shared vertices).
    out.emplace_back("offset_cubes", join({box_from({-0.04, -0.02, -0.02}, {0.04, 0.04, 0.04}),
                                           box_from({0.0, -0.011, -0.007}, {0.025, 0.025, 0.025})}));
    // An L: a bar with an upright standing on one end of it (concave corner).
    out.emplace_back("l_parts", join({box_from({-0.05, -0.015, -0.0075}, {0.10, 0.03, 0.015}),
                                      box_from({0.035, -0.015, 0.0075}, {0.015, 0.03, 0.05})}));
    // A U: a base with two walls on it (concave, coincident faces).
    out.emplace_back("u_parts", join({box_from({-0.04, -0.015, -0.005}, {0.08, 0.03, 0.01}),
                                      box_from({-0.04, -0.015, 0.005}, {0.01, 0.03, 0.045}),
                                      box_from({0.03, -0.015, 0.005}, {0.01, 0.03, 0.045})}));
    // A table: a plate on four legs touching its underside.
    out.emplace_back("table_parts", join({box_from({-0.05, -0.05, 0.04}, {0.10, 0.10, 0.005}),
                                          box_from({-0.05, -0.05, 0.0}, {0.008, 0.008, 0.04}),
                                          box_from({0.042, -0.05, 0.0}, {0.008, 0.008, 0.04}),
                                          box_from({-0.05, 0.042, 0.0}, {0.008, 0.008, 0.04}),
                                          box_from({0.042, 0.042, 0.0}, {0.008, 0.008, 0.04})}));
    // Overlapping parts: a dumbbell, two cylinders pushed into a central box.
    out.emplace_back("dumbbell_overlap", join({box_from({-0.02, -0.015, -0.015}, {0.04, 0.03, 0.03}),
                                               cylinder_x(0.025, 0.04, {-0.03, 0, 0}),
                                               cylinder_x(0.025, 0.04, {0.03, 0, 0})}));
    // Two overlapping boxes whose top and bottom faces are coplanar (same orientation).
    out.emplace_back("coplanar_overlap", join({box_from({-0.04, -0.02, -0.01}, {0.06, 0.04, 0.02}),
                                               box_from({-0.02, -0.02, -0.01}, {0.06, 0.04, 0.02})}));
    return out;
}

inline void write_obj(const std::string& path, const Mesh& m) {
    std::ofstream f(path);
    f.precision(9);
    for (const auto& v : m.vertices) f << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
    for (const auto& t : m.triangles) f << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
}

}  // namespace sgg::drop_meshes
