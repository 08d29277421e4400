// Scene description for one dropped scene: which objects (procedural or from
// mesh files), their materials, the support (plane or bin) and the initial drop
// poses. Everything is drawn from the scene seed; physics.cpp then moves the
// objects to rest.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/mesh.hpp"

namespace sgg::detail {

struct Material {
    float albedo = 0.5f;             // diffuse reflectance in the projector's near infrared
    float specular = 0.0f;           // Blinn-Phong lobe strength
    float specular_exponent = 10.0f;
    bool dark = false;
    bool shiny = false;
    // The colour camera's diffuse reflectance, linear RGB: a hue and saturation of the seed's
    // at the luminance of `albedo` (so dark stays dark), clamped to 1 per channel.
    Vec3f colour = Vec3f::Constant(0.5f);
};

// A colour of luminance `albedo` (Rec. 709 weights) with the given hue in [0, 1) and
// saturation in [0, 1] (HSV's), each channel clamped to 1.
Vec3f colour_of(float albedo, float hue, float saturation);

struct SceneObject {
    std::shared_ptr<const Mesh> mesh;  // object frame, centred; shared with the mesh cache
    int32_t family_id = 0;             // the family, or the mesh index when from_mesh
    bool from_mesh = false;
    std::array<float, 8> params{};
    Material material;
    Iso3d pose_world = Iso3d::Identity();  // world_from_object
};

// Value-noise texture of the support plane, evaluated in world x/y. The noise
// lattice is a seeded table that tiles every kLattice cells (metres apart, so
// the repetition is never in view); a table lookup is far cheaper per pixel
// than hashing the lattice corners.
struct SupportTexture {
    static constexpr int kLattice = 256;
    // at(): two octaves of value noise, the second kSecondScale times finer and offset by
    // (kSecondOffsetX, kSecondOffsetY) cells so that its lattice does not align with the
    // first, mixed with these weights. (The render's vector row, shade_rows.cpp, reads them too.)
    static constexpr float kFirstWeight = 0.65f, kSecondWeight = 0.35f;
    static constexpr float kSecondScale = 3.1f, kSecondOffsetX = 17.3f, kSecondOffsetY = 41.9f;
    float albedo = 0.5f;
    // The colour camera's reflectance is at(x, y) times this tint (colour_of(1, ...): of
    // luminance 1 where no channel clips).
    Vec3f tint = Vec3f::Ones();
    float contrast = 0.2f;     // relative amplitude of the texture
    float cell_m = 0.02f;      // size of one noise cell
    std::vector<float> lattice; // kLattice^2 values in [0, 1)
    void set_seed(uint64_t seed);
    float at(float x, float y) const;
};

struct Bin {
    bool present = false;
    double inner_x = 0, inner_y = 0, inner_z = 0, wall = 0;
    struct Box {
        Vec3d half, centre;  // world frame, axis-aligned
        Vec3d outward;       // unit direction away from the bin's inside
    };
    static constexpr size_t kFloorIndex = 0;
    // Floor (first) and four walls (floor top at z = wall); physics thickens them outwards.
    std::vector<Box> boxes() const;
    // The same boxes as closed meshes, for rendering.
    std::vector<Mesh> parts() const;
    double floor_top() const { return present ? wall : 0.0; }
};

struct Scene {
    std::vector<SceneObject> objects;
    Bin bin;
    SupportTexture support;
    bool settled = false;
    double settle_time_s = 0;
};

// Closed box mesh centred at `centre` with half extents `half`.
Mesh make_box_mesh(const Vec3d& half, const Vec3d& centre = Vec3d::Zero());

// The object's mesh moved into the world frame by its pose (world_from_object): the one
// form in which every stage that meets the objects in the world (the drop, its support
// gaps, the view) takes them, so that all of them see the same float vertices.
Mesh world_mesh(const SceneObject& obj);

// What build_scene draws a scene from (config.cpp fills it from sgg_config; these
// defaults are sgg_config_init's).
struct SceneParams {
    int32_t min_objects = 1, max_objects = 1;
    double dark_probability = 0.15;   // chance an object gets a dark albedo
    double shiny_probability = 0.2;   // chance an object gets a strong specular lobe
    bool use_bin = false;             // else a support plane
    double bin_inner_x = 0.36, bin_inner_y = 0.26, bin_inner_z = 0.12;  // a small load carrier (KLT-like)
    double bin_wall = 0.008;
    double support_albedo_min = 0.2, support_albedo_max = 0.7;
    double drop_height_min = 0.05, drop_height_max = 0.25;  // lowest point above the support
};

// Where objects come from: procedural families or meshes loaded at context creation.
// Where each object of a scene comes from: a family of `families`, a loaded mesh, or,
// mixed, one of a family, a random object and a mesh drawn per object with the weights.
struct ObjectSource {
    enum class Kind { kFamilies, kMeshes, kMixed } kind = Kind::kFamilies;
    std::vector<int32_t> families;                     // allowed family ids
    int32_t detail = 32;
    std::vector<std::shared_ptr<const Mesh>> meshes;   // loaded files, index = mesh index
    double weight_families = 1.0, weight_random = 0.0, weight_meshes = 0.0;  // kMixed
};

// Draws objects, materials, support/bin and initial drop poses from scene_seed.
Scene build_scene(const SceneParams& params, const ObjectSource& source, uint64_t scene_seed);

}  // namespace sgg::detail
