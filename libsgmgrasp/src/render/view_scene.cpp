#include "render/view_scene.hpp"

namespace sgg::detail {
namespace {

// Support plane as a large quad (two triangles) around the aim point; big
// enough to fill the view at the largest distance and tilt.
Mesh support_quad(const Vec3d& centre, double half) {
    Mesh m;
    m.vertices = {Vec3f(float(centre.x() - half), float(centre.y() - half), 0.0f),
                  Vec3f(float(centre.x() + half), float(centre.y() - half), 0.0f),
                  Vec3f(float(centre.x() + half), float(centre.y() + half), 0.0f),
                  Vec3f(float(centre.x() - half), float(centre.y() + half), 0.0f)};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

}  // namespace

void assemble_view(const Scene& scene, const Iso3d& world_from_camera, ViewScene& view) {
    const Iso3d camera_from_world = world_from_camera.inverse();
    SurfaceMaterials& materials = view.materials;
    materials.support = scene.support;  // owned: the view outlives the scene
    materials.world_from_camera = Eigen::Affine3f(world_from_camera.matrix().cast<float>());
    auto add = [&](const Mesh& world_mesh, int32_t instance, const Material& m, bool textured) {
        Mesh cam = world_mesh;
        cam.transform(Eigen::Affine3d(camera_from_world.matrix()));
        const unsigned id = view.rtc.add_mesh(cam, instance);
        if (materials.by_geometry.size() <= id) {
            materials.by_geometry.resize(id + 1);
            materials.textured_support.resize(id + 1, false);
        }
        materials.by_geometry[id] = m;
        materials.textured_support[id] = textured;
        return cam;
    };
    add(support_quad(world_from_camera.translation(), 4.0), kSupportInstance, Material{}, true);
    Material bin_material;
    bin_material.albedo = 0.35f;
    bin_material.specular = 0.1f;
    bin_material.specular_exponent = 20.0f;
    bin_material.colour = colour_of(bin_material.albedo, 0.6f, 0.7f);  // a blue plastic load carrier
    // The bin floor is a support surface (mask 0, like the plane); the walls are
    // the bin (mask 255), which grasps must keep their jaws clear of.
    const std::vector<Mesh> bin_parts = scene.bin.parts();
    for (size_t i = 0; i < bin_parts.size(); ++i)
        add(bin_parts[i], i == Bin::kFloorIndex ? kSupportInstance : kBinInstance, bin_material, false);

    view.object_meshes.clear();
    view.object_meshes.reserve(scene.objects.size());
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        const SceneObject& obj = scene.objects[i];
        view.object_meshes.push_back(add(world_mesh(obj), int32_t(i + 1), obj.material, false));
    }
    view.rtc.commit();
}

}  // namespace sgg::detail
