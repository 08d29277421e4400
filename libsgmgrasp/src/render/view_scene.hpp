// The scene of one view as the renderer and the annotator see it: the support, the bin
// and the dropped objects moved into the left camera frame, in one Embree scene, with
// the material of each geometry.
#pragma once

#include <vector>

#include "core/camera.hpp"
#include "core/ray_scene.hpp"
#include "render/stereo_render.hpp"
#include "scene/scene.hpp"

namespace sgg::detail {

struct ViewScene {
    explicit ViewScene(const EmbreeDevice& device) : rtc(device) {}
    EmbreeScene rtc;                   // committed
    SurfaceMaterials materials;        // by geometry id
    std::vector<Mesh> object_meshes;   // left camera frame, object i has instance i + 1
};

// Fills `view` (freshly built) with `scene` seen from world_from_camera. The view copies
// what it needs (meshes, materials, the support texture): it holds no reference to `scene`.
void assemble_view(const Scene& scene, const Iso3d& world_from_camera, ViewScene& view);

}  // namespace sgg::detail
