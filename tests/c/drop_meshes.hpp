// What the physics tests and benchmarks/bench_drop.cpp drop, so that the benchmark measures
// the cases the tests check: their config, the procedural families, and multi-part meshes
// with the features that broke the drop's penetration test: convex parts that touch along
// coincident faces (with and without shared vertices), partial coincident faces with
// T-junctions, overlapping parts, coplanar faces of the same orientation, and concave
// unions. Each part is a closed, outward box or cylinder; the parts are appended into one
// mesh, as a loader returns a multi-part file, and both write them as OBJ files and load
// them through the library's loader (multipart_source).
#pragma once

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "config.hpp"
#include "core/mesh.hpp"
#include "scene/mesh_io.hpp"
#include "scene/procedural.hpp"
#include "scene/scene.hpp"

namespace sgg::drop_meshes {

using detail::Mesh;
using detail::ObjectSource;
using detail::Vec3d;

// The library's defaults with lo..hi objects, on the plane or in the bin.
inline sgg_config drop_config(int lo, int hi, bool bin) {
    sgg_config c = detail::default_config();
    c.min_objects = lo;
    c.max_objects = hi;
    c.use_bin = bin;
    return c;
}

// Every procedural shape family (random objects excluded).
inline ObjectSource all_families() {
    ObjectSource s;
    for (int f = 0; f < detail::kShapeFamilyCount; ++f) s.families.push_back(f);
    return s;
}

// Every mesh file of `dir`, loaded by the library's loader as a mesh directory is.
inline ObjectSource mesh_dir_source(const std::string& dir, double scale) {
    ObjectSource s;
    s.kind = ObjectSource::Kind::kMeshes;
    for (const auto& file : detail::list_mesh_files(dir))
        s.meshes.push_back(std::make_shared<const Mesh>(detail::load_mesh_file(file, scale, 0.0, nullptr)));
    return s;
}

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

// multipart_meshes() written as OBJ files into `dir` (emptied first) and loaded back.
inline ObjectSource multipart_source(const std::filesystem::path& dir) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    for (const auto& [name, mesh] : multipart_meshes()) write_obj((dir / (name + ".obj")).string(), mesh);
    return mesh_dir_source(dir.string(), 1.0);
}

}  // namespace sgg::drop_meshes
