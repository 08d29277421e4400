// Grasp annotation speed: ms per object at the default N (300 candidates, ~45k pairs)
// on one thread, for a few shapes lying on a support plane under a camera looking down
// (the hand-built scenes of tests/c/test_scenes.hpp, with their ray-cast instance mask).
// Usage: bench_annotate [repeats]   (default 50; prints the median and the best run)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "../tests/c/test_scenes.hpp"
#include "annotate/annotate.hpp"

using namespace sgg::detail;
using namespace sgg::test_scenes;

namespace {

struct Shape {
    std::string name;
    Mesh mesh;
};

}  // namespace

int main(int argc, char** argv) {
    const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 50;
    std::vector<Shape> shapes;
    shapes.push_back({"box 6x4x3 cm", box_at({0.03f, 0.02f, 0.015f}, pose({0, 0, kSupportZ - 0.015}, 0.3))});
    shapes.push_back({"cylinder standing r2.5 (64 seg)",
                      cylinder_at(0.025f, 0.04f, 64, pose({0, 0, kSupportZ - 0.04}))});
    shapes.push_back({"cylinder lying r2.5 (64 seg)",
                      cylinder_at(0.025f, 0.06f, 64, pose({0, 0, kSupportZ - 0.025}, 0.7, kPi / 2))});
    shapes.push_back({"sphere r3 (48x96, 9k tris)", sphere_at(0.03f, 96, {0, 0, kSupportZ - 0.03})});

    const AnnotateParams params;
    std::printf("bench_annotate: N=%d candidates/object, 1 thread, %d repeats\n",
                params.candidates_per_object, repeats);
    std::printf("%-34s %8s %10s %10s %8s\n", "shape", "tris", "median ms", "best ms", "grasps");
    for (const Shape& shape : shapes) {
        TestScene scene;
        scene.add_object(shape.mesh, 1);
        const AnnotateInput& in = scene.build();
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
