// Grasp annotation speed: ms per object at the default N (300 candidates, ~45k pairs)
// on one thread, for a few shapes lying on a support plane under a camera looking down.
// Usage: bench_annotate [repeats]   (default 50; prints the median and the best run)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "annotate.hpp"

using namespace sgg::detail;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kSupportZ = 0.55f;

void orient_outward(Mesh& m) {  // convex shapes only
    Vec3f centre = Vec3f::Zero();
    for (const auto& v : m.vertices) centre += v;
    centre /= float(m.vertices.size());
    for (size_t f = 0; f < m.triangles.size(); ++f) {
        const auto& t = m.triangles[f];
        const Vec3f mid = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0f;
        if (m.face_normal_area(f).dot(mid - centre) < 0) std::swap(m.triangles[f][1], m.triangles[f][2]);
    }
}

Eigen::Affine3d pose(const Vec3d& centre, double yaw = 0, double roll_x = 0) {
    return Eigen::Translation3d(centre) * Eigen::AngleAxisd(yaw, Vec3d::UnitZ()) *
           Eigen::AngleAxisd(roll_x, Vec3d::UnitX());
}

Mesh make_box(const Vec3f& half, const Eigen::Affine3d& t) {
    Mesh m;
    for (int i = 0; i < 8; ++i)
        m.vertices.emplace_back((i & 1) ? half.x() : -half.x(), (i & 2) ? half.y() : -half.y(),
                                (i & 4) ? half.z() : -half.z());
    const int quads[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                             {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
    for (const auto& q : quads) {
        m.triangles.emplace_back(q[0], q[1], q[2]);
        m.triangles.emplace_back(q[0], q[2], q[3]);
    }
    orient_outward(m);
    m.transform(t);
    return m;
}

Mesh make_cylinder(float radius, float half_length, int segments, const Eigen::Affine3d& t) {
    Mesh m;
    for (int k = 0; k < segments; ++k) {
        const double a = 2 * kPi * k / segments;
        m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), -half_length);
        m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), half_length);
    }
    const int bottom = int(m.vertices.size()), top = bottom + 1;
    m.vertices.emplace_back(0, 0, -half_length);
    m.vertices.emplace_back(0, 0, half_length);
    for (int k = 0; k < segments; ++k) {
        const int a0 = 2 * k, a1 = 2 * k + 1, b0 = 2 * ((k + 1) % segments), b1 = b0 + 1;
        m.triangles.emplace_back(a0, b0, b1);
        m.triangles.emplace_back(a0, b1, a1);
        m.triangles.emplace_back(bottom, b0, a0);
        m.triangles.emplace_back(top, a1, b1);
    }
    orient_outward(m);
    m.transform(t);
    return m;
}

Mesh make_sphere(float radius, int stacks, int slices, const Vec3d& centre) {
    Mesh m;
    m.vertices.emplace_back(0, 0, -radius);
    for (int s = 1; s < stacks; ++s) {
        const double polar = kPi * s / stacks;
        for (int k = 0; k < slices; ++k) {
            const double a = 2 * kPi * k / slices;
            m.vertices.emplace_back(radius * std::sin(polar) * std::cos(a),
                                    radius * std::sin(polar) * std::sin(a), -radius * std::cos(polar));
        }
    }
    m.vertices.emplace_back(0, 0, radius);
    const int last = int(m.vertices.size()) - 1;
    auto ring = [&](int s, int k) { return 1 + (s - 1) * slices + (k % slices); };
    for (int k = 0; k < slices; ++k) {
        m.triangles.emplace_back(0, ring(1, k), ring(1, k + 1));
        m.triangles.emplace_back(last, ring(stacks - 1, k), ring(stacks - 1, k + 1));
        for (int s = 1; s + 1 < stacks; ++s) {
            m.triangles.emplace_back(ring(s, k), ring(s + 1, k), ring(s + 1, k + 1));
            m.triangles.emplace_back(ring(s, k), ring(s + 1, k + 1), ring(s, k + 1));
        }
    }
    orient_outward(m);
    m.transform(pose(centre));
    return m;
}

Mesh make_support() {
    Mesh m;
    m.vertices = {{-2, -2, kSupportZ}, {2, -2, kSupportZ}, {2, 2, kSupportZ}, {-2, 2, kSupportZ}};
    m.triangles = {{0, 2, 1}, {0, 3, 2}};
    return m;
}

struct Shape {
    std::string name;
    Mesh mesh;
};

}  // namespace

int main(int argc, char** argv) {
    const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 50;
    std::vector<Shape> shapes;
    shapes.push_back({"box 6x4x3 cm", make_box({0.03f, 0.02f, 0.015f}, pose({0, 0, kSupportZ - 0.015}, 0.3))});
    shapes.push_back({"cylinder standing r2.5 (64 seg)",
                      make_cylinder(0.025f, 0.04f, 64, pose({0, 0, kSupportZ - 0.04}))});
    shapes.push_back({"cylinder lying r2.5 (64 seg)",
                      make_cylinder(0.025f, 0.06f, 64, pose({0, 0, kSupportZ - 0.025}, 0.7, kPi / 2))});
    shapes.push_back({"sphere r3 (48x96, 9k tris)", make_sphere(0.03f, 48, 96, {0, 0, kSupportZ - 0.03})});

    EmbreeDevice device(1);
    const AnnotateParams params;
    std::printf("bench_annotate: N=%d candidates/object, 1 thread, %d repeats\n",
                params.candidates_per_object, repeats);
    std::printf("%-34s %8s %10s %10s %8s\n", "shape", "tris", "median ms", "best ms", "grasps");
    for (const Shape& shape : shapes) {
        EmbreeScene scene(device);
        scene.add_mesh(shape.mesh, 1);
        scene.add_mesh(make_support(), kSupportInstance);
        scene.commit();
        AnnotateInput in;
        // The annotator reads the mask only under the rectangles' jaws; with one object the
        // ids there never reject, so a mask of the object's own id everywhere costs the same.
        std::vector<uint8_t> mask(size_t(in.intrinsics.width) * in.intrinsics.height, 1);
        in.objects.push_back({&shape.mesh, 1});
        in.scene = &scene;
        in.mask = mask.data();
        std::vector<double> ms;
        size_t grasps = 0;
        for (int r = 0; r < repeats; ++r) {
            const auto start = std::chrono::steady_clock::now();
            grasps = annotate_grasps(in, params, uint64_t(r)).size();
            const auto stop = std::chrono::steady_clock::now();
            ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
        }
        std::sort(ms.begin(), ms.end());
        std::printf("%-34s %8zu %10.3f %10.3f %8zu\n", shape.name.c_str(), shape.mesh.triangle_count(),
                    ms[ms.size() / 2], ms.front(), grasps);
    }
    return 0;
}
