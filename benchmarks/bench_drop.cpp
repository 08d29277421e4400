// The drop's outcome: how far each object ends above what supports it
// (support_gaps: vertical rays on the exact meshes), how often the drop says it settled,
// and the physics time, over N scene seeds per configuration:
//   plane / bin with the procedural families (1-5 objects), one ball in the bin (the
//   bin-corner case), and the multi-part meshes of tests/c/drop_meshes.hpp (written as OBJ
//   files and loaded by the library's loader) on the plane and in the bin; optionally a
//   directory of your own meshes (--mesh-dir DIR, --mesh-scale S).
// Usage: bench_drop [seeds=40] [--mesh-dir DIR] [--mesh-scale S] [--only NAME] [--list]
//   --list prints every object above 1 mm (config, seed, object, gap, position).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "../tests/c/drop_meshes.hpp"
#include "config.hpp"
#include "scene/mesh_io.hpp"
#include "scene/physics.hpp"
#include "scene/procedural.hpp"
#include "scene/scene.hpp"

using namespace sgg::detail;
using namespace sgg::drop_meshes;

namespace {

struct Case {
    std::string name;
    sgg_config config;
    ObjectSource source;
};

}  // namespace

int main(int argc, char** argv) {
    int seeds = 40;
    std::string mesh_dir, only;
    double mesh_scale = 1.0;
    bool list = false;
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--mesh-dir") == 0 && i + 1 < argc)
            mesh_dir = argv[++i];
        else if (std::strcmp(argv[i], "--mesh-scale") == 0 && i + 1 < argc)
            mesh_scale = std::atof(argv[++i]);
        else if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc)
            only = argv[++i];
        else if (std::strcmp(argv[i], "--list") == 0)
            list = true;
        else
            seeds = std::max(1, std::atoi(argv[i]));
    }
    const ObjectSource parts = multipart_source(std::filesystem::temp_directory_path() / "sgmgrasp_bench_drop_meshes");
    ObjectSource ball;
    ball.families = {9};

    std::vector<Case> cases = {
        {"plane", drop_config(1, 5, false), all_families()},
        {"bin", drop_config(1, 5, true), all_families()},
        {"bin_ball", drop_config(1, 1, true), ball},
        {"parts_plane", drop_config(1, 4, false), parts},
        {"parts_bin", drop_config(1, 4, true), parts},
    };
    if (!mesh_dir.empty()) {
        const ObjectSource own = mesh_dir_source(mesh_dir, mesh_scale);
        cases.push_back({"dir_plane", drop_config(1, 4, false), own});
        cases.push_back({"dir_bin", drop_config(1, 4, true), own});
    }
    std::printf("drop outcome over %d scene seeds per case (gap: vertical distance to what is below)\n", seeds);
    std::printf("%-12s %7s %8s %8s %8s %9s %9s %10s\n", "case", "objects", ">1mm", ">3mm", "settled", "max mm",
                "hover ok", "physics ms");
    EmbreeDevice device(1);
    for (const Case& c : cases) {
        if (!only.empty() && c.name != only) continue;
        int total = 0, over1 = 0, over3 = 0, settled = 0, hover_flagged = 0, hover_scenes = 0;
        double worst = 0;
        std::vector<double> ms;
        for (int seed = 0; seed < seeds; ++seed) {
            Scene scene = build_scene(scene_params_of(c.config), c.source, uint64_t(seed));
            const auto t0 = std::chrono::steady_clock::now();
            try {
                simulate_drop(scene, physics_params_of(c.config), device);
            } catch (const std::exception& e) {
                std::printf("  %s seed %d: %s\n", c.name.c_str(), seed, e.what());
                continue;
            }
            ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
            const std::vector<double> gaps = support_gaps(scene, device);
            bool hover = false;
            for (size_t i = 0; i < gaps.size(); ++i) {
                ++total;
                over1 += gaps[i] > 0.001;
                over3 += gaps[i] > 0.003;
                hover |= gaps[i] > 0.001;
                worst = std::max(worst, gaps[i]);
                if (list && gaps[i] > 0.001) {
                    const Vec3d p = scene.objects[i].pose_world.translation();
                    std::printf("  %s seed %d object %zu (family %d): %.1f mm above, at (%.3f, %.3f, %.3f)%s\n",
                                c.name.c_str(), seed, i, scene.objects[i].family_id, 1e3 * gaps[i], p.x(), p.y(),
                                p.z(), scene.settled ? " settled=1" : " settled=0");
                }
            }
            settled += scene.settled;
            hover_scenes += hover;
            hover_flagged += hover && !scene.settled;
        }
        std::sort(ms.begin(), ms.end());
        std::printf("%-12s %7d %7.1f%% %7.1f%% %7.1f%% %9.1f %5d/%-3d %10.1f\n", c.name.c_str(), total,
                    100.0 * over1 / std::max(1, total), 100.0 * over3 / std::max(1, total),
                    100.0 * settled / seeds, 1e3 * worst, hover_flagged, hover_scenes,
                    ms.empty() ? 0.0 : ms[ms.size() / 2]);
    }
    std::printf("hover ok: scenes with an object above 1 mm that report settled = 0, of all such scenes\n");
    return 0;
}
