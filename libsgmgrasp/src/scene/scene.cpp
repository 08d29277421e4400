#include "scene/scene.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "scene/procedural.hpp"
#include "core/rng.hpp"

namespace sgg::detail {

namespace {

// kStreamColours is drawn after the others' draws were fixed: a stream of its own, so the
// colours changed nothing that the IR images and the labels had drawn before.
enum SceneStream : uint64_t {
    kStreamObjects = 1, kStreamMaterials = 2, kStreamPoses = 3, kStreamSupport = 4, kStreamColours = 5
};
// Saturation ranges of the colours: objects anything from grey to strong, supports (tables,
// cardboard, trays) muted.
constexpr double kObjectSaturationMax = 0.9, kSupportSaturationMax = 0.35;

Material random_material(const SceneParams& params, Rng& rng) {
    Material m;
    m.dark = rng.bernoulli(params.dark_probability);
    m.shiny = rng.bernoulli(params.shiny_probability);
    m.albedo = float(m.dark ? rng.uniform(0.008, 0.035) : rng.uniform(0.2, 0.9));
    if (m.shiny) {
        m.specular = float(rng.uniform(0.6, 1.5));
        m.specular_exponent = float(rng.uniform(60, 400));
    } else {
        m.specular = float(rng.uniform(0.0, 0.15));
        m.specular_exponent = float(rng.uniform(4, 30));
    }
    return m;
}

}  // namespace

Vec3f colour_of(float albedo, float hue, float saturation) {
    // HSV with value 1: the six sectors of the hue circle.
    const float h = 6.0f * (hue - std::floor(hue));
    const float sector = std::floor(h), f = h - sector;
    const float lo = 1.0f - saturation, falling = 1.0f - saturation * f, rising = 1.0f - saturation * (1.0f - f);
    Vec3f rgb;
    switch (int(sector) % 6) {
        case 0: rgb = Vec3f(1.0f, rising, lo); break;
        case 1: rgb = Vec3f(falling, 1.0f, lo); break;
        case 2: rgb = Vec3f(lo, 1.0f, rising); break;
        case 3: rgb = Vec3f(lo, falling, 1.0f); break;
        case 4: rgb = Vec3f(rising, lo, 1.0f); break;
        default: rgb = Vec3f(1.0f, lo, falling); break;
    }
    const float luminance = 0.2126f * rgb.x() + 0.7152f * rgb.y() + 0.0722f * rgb.z();
    return (rgb * (albedo / luminance)).cwiseMin(1.0f);
}

void SupportTexture::set_seed(uint64_t seed) {
    Rng rng(seed);
    lattice.resize(size_t(kLattice) * kLattice);
    for (auto& v : lattice) v = float(rng.uniform());
}

float SupportTexture::at(float x, float y) const {
    // Bilinear value noise, two octaves: a wood/cardboard-like low-contrast texture.
    auto octave = [this](float px, float py) {
        const float fx = std::floor(px), fy = std::floor(py);
        const int ix = int(fx) & (kLattice - 1), iy = int(fy) & (kLattice - 1);
        const int jx = (ix + 1) & (kLattice - 1), jy = (iy + 1) & (kLattice - 1);
        const float tx = px - fx, ty = py - fy;
        const float* row0 = &lattice[size_t(iy) * kLattice];
        const float* row1 = &lattice[size_t(jy) * kLattice];
        return (row0[ix] * (1 - tx) + row0[jx] * tx) * (1 - ty) + (row1[ix] * (1 - tx) + row1[jx] * tx) * ty;
    };
    const float u = x / cell_m, v = y / cell_m;
    const float n = kFirstWeight * octave(u, v) +
                    kSecondWeight * octave(u * kSecondScale + kSecondOffsetX, v * kSecondScale + kSecondOffsetY);
    return std::clamp(albedo * (1.0f + contrast * 2.0f * (n - 0.5f)), 0.0f, 1.0f);
}

Mesh make_box_mesh(const Vec3d& half, const Vec3d& centre) {
    Mesh m = make_box(2 * half.x(), 2 * half.y(), 2 * half.z());
    m.transform(Eigen::Affine3d(Eigen::Translation3d(centre)));
    return m;
}

Mesh world_mesh(const SceneObject& obj) {
    Mesh m = *obj.mesh;
    m.transform(Eigen::Affine3d(obj.pose_world.matrix()));
    return m;
}

std::vector<Bin::Box> Bin::boxes() const {
    if (!present) return {};
    const double hx = inner_x / 2, hy = inner_y / 2, t = wall;
    const double wall_h = inner_z + t;  // walls stand on the plane and reach inner_z above the floor
    return {
        {{hx + t, hy + t, t / 2}, {0, 0, t / 2}, {0, 0, -1}},
        {{t / 2, hy + t, wall_h / 2}, {hx + t / 2, 0, wall_h / 2}, {1, 0, 0}},
        {{t / 2, hy + t, wall_h / 2}, {-hx - t / 2, 0, wall_h / 2}, {-1, 0, 0}},
        {{hx, t / 2, wall_h / 2}, {0, hy + t / 2, wall_h / 2}, {0, 1, 0}},
        {{hx, t / 2, wall_h / 2}, {0, -hy - t / 2, wall_h / 2}, {0, -1, 0}},
    };
}

std::vector<Mesh> Bin::parts() const {
    std::vector<Mesh> parts;
    for (const Box& b : boxes()) parts.push_back(make_box_mesh(b.half, b.centre));
    return parts;
}

Scene build_scene(const SceneParams& params, const ObjectSource& source, uint64_t scene_seed) {
    Scene scene;
    Rng object_rng(derive_seed(scene_seed, kStreamObjects));
    Rng material_rng(derive_seed(scene_seed, kStreamMaterials));
    Rng pose_rng(derive_seed(scene_seed, kStreamPoses));
    Rng support_rng(derive_seed(scene_seed, kStreamSupport));

    const int count = int(object_rng.uniform_int(params.min_objects, params.max_objects));
    using Kind = ObjectSource::Kind;
    for (int i = 0; i < count; ++i) {
        SceneObject obj;
        enum { kFamily, kRandom, kMesh } from = source.kind == Kind::kMeshes ? kMesh : kFamily;
        if (source.kind == Kind::kMixed) {
            const double total = source.weight_families + source.weight_random + source.weight_meshes;
            const double u = object_rng.uniform() * total;
            // A source of weight 0 is never drawn, even where u rounds onto a boundary.
            const bool no_random = source.weight_random == 0, no_meshes = source.weight_meshes == 0;
            from = u < source.weight_families || (no_random && no_meshes)        ? kFamily
                   : u < source.weight_families + source.weight_random || no_meshes ? kRandom
                                                                                    : kMesh;
        }
        if (from == kMesh) {
            obj.from_mesh = true;
            obj.family_id = int32_t(object_rng.uniform_int(0, int64_t(source.meshes.size()) - 1));
            obj.mesh = source.meshes[size_t(obj.family_id)];
            const Eigen::Vector3f size = obj.mesh->bounds().sizes();
            obj.params = {size.x(), size.y(), size.z(), 0, 0, 0, 0, 0};
        } else {
            obj.family_id = from == kRandom ? kRandomFamily
                                            : source.families[size_t(object_rng.uniform_int(
                                                  0, int64_t(source.families.size()) - 1))];
            ProceduralObject p = make_procedural_object(obj.family_id, object_rng, source.detail);
            obj.params = p.params;
            obj.mesh = std::make_shared<const Mesh>(std::move(p.mesh));
        }
        obj.material = random_material(params, material_rng);
        scene.objects.push_back(std::move(obj));
    }

    scene.bin.present = params.use_bin;
    if (scene.bin.present) {
        scene.bin.inner_x = params.bin_inner_x;
        scene.bin.inner_y = params.bin_inner_y;
        scene.bin.inner_z = params.bin_inner_z;
        scene.bin.wall = params.bin_wall;
    }
    scene.support.albedo = float(support_rng.uniform(params.support_albedo_min, params.support_albedo_max));
    scene.support.contrast = float(support_rng.uniform(0.0, 0.5));
    scene.support.cell_m = float(support_rng.uniform(0.005, 0.05));
    scene.support.set_seed(support_rng.next_u64());

    Rng colour_rng(derive_seed(scene_seed, kStreamColours));
    for (auto& obj : scene.objects) {
        const float hue = float(colour_rng.uniform()), saturation = float(colour_rng.uniform(0.0, kObjectSaturationMax));
        obj.material.colour = colour_of(obj.material.albedo, hue, saturation);
    }
    {
        const float hue = float(colour_rng.uniform()), saturation = float(colour_rng.uniform(0.0, kSupportSaturationMax));
        scene.support.tint = colour_of(1.0f, hue, saturation);
    }

    // Initial poses: random orientation, stacked in height so no two objects
    // overlap before the drop; spread over the bin floor or a disc on the plane.
    double next_bottom = scene.bin.floor_top() + pose_rng.uniform(params.drop_height_min, params.drop_height_max);
    for (auto& obj : scene.objects) {
        const Eigen::Quaterniond q = uniform_rotation(pose_rng);
        double radius = 0;
        for (const auto& v : obj.mesh->vertices) radius = std::max(radius, double(v.norm()));
        double spread_x, spread_y;
        if (scene.bin.present) {
            spread_x = std::max(0.0, scene.bin.inner_x / 2 - radius);
            spread_y = std::max(0.0, scene.bin.inner_y / 2 - radius);
        } else {
            spread_x = spread_y = count > 1 ? 0.06 : 0.0;
        }
        const double x = pose_rng.uniform(-spread_x, spread_x);
        const double y = pose_rng.uniform(-spread_y, spread_y);
        obj.pose_world = Iso3d::Identity();
        obj.pose_world.linear() = q.toRotationMatrix();
        obj.pose_world.translation() = Vec3d(x, y, next_bottom + radius);
        next_bottom += 2 * radius + 0.01;
    }
    return scene;
}

}  // namespace sgg::detail
