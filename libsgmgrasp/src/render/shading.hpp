// The renderer's shading model, one point at a time: the render settings (light, exposure,
// noise), the materials of a view's geometries, the radiance a visible point sends to the
// camera and the 8-bit value the sensor reads for it. The renderer (stereo_render.hpp) shades a row
// of pixels at a time (shade_rows.hpp), with code that gives these functions' results bit
// for bit; both build on this header, which knows neither.
#pragma once

#include <cstdint>
#include <vector>

#include "core/camera.hpp"
#include "core/isa.hpp"
#include "render/projector.hpp"
#include "scene/scene.hpp"

namespace sgg::detail {

// The distance at which the light powers and the exposure are stated: a lit dot this far
// from the projector, facing it, gets `projector_power`; `exposure` applies at this
// camera height (the sensor's auto exposure scales it with the squared height).
constexpr double kReferenceDistanceM = 0.5;
constexpr float kReferenceDistance2 = float(kReferenceDistanceM * kReferenceDistanceM);
// Materials with a specular coefficient at most this are matte: no highlight is computed.
constexpr float kMinSpecular = 1e-3f;

struct RenderSettings {
    Intrinsics intrinsics;
    double ambient = 0.08;
    bool second_light = false;
    double second_light_power = 0.5;
    Vec3d second_light_position = Vec3d::Zero();  // left camera frame
    double exposure = 0.8;     // radiance -> digital numbers (x 255), at this view's height
    double gain = 1.0;
    double shot_noise = 0.6;   // std = shot_noise * sqrt(signal in DN)
    double read_noise = 2.0;   // std in DN
    int supersampling = 1;     // rays per pixel side
    int threads = 1;
    uint64_t noise_seed = 0;
    ShadeIsa shade_isa = ShadeIsa::kScalar;
};

// What the shader needs per Embree geometry id.
struct SurfaceMaterials {
    std::vector<Material> by_geometry;     // index = geometry id
    std::vector<bool> textured_support;    // geometry uses the support texture
    // For geometries with textured_support: a copy of the scene's texture (256 KiB), so that a
    // view, and a sample holding it, outlives the scene it was assembled from.
    SupportTexture support;
    Eigen::Affine3f world_from_camera = Eigen::Affine3f::Identity();  // texture lookups
};

// One visible point as the shader sees it, in the left camera frame.
struct SurfacePoint {
    Vec3f point, normal, view;  // normal faces the camera; view points back to it (unit; set for specular materials only)
    unsigned geometry;          // EmbreeScene geometry id: the material
    float pattern;              // projector pattern reaching it, 0 in shadow
    float second_cosine;        // cosine to the room light, 0 in shadow or facing away
};

// The radiance the point sends to the camera: its albedo (or the support's texture) under
// the ambient light, the projector's dots and the room light, plus the projector's
// specular highlight. It is the sum of the two parts below, which the renderer computes
// separately (the first a row at a time, shade_rows.hpp; the second for specular
// materials only).
float surface_radiance(const SurfacePoint& s, const SurfaceMaterials& materials, const Projector& projector,
                       const RenderSettings& settings);
// The albedo: the material's, or the support's texture at the point.
float surface_albedo(const SurfacePoint& s, const SurfaceMaterials& materials);
// The diffuse radiance for that albedo, and the highlight of material m (0 for matte ones).
float diffuse_radiance(const SurfacePoint& s, float albedo, const Projector& projector,
                       const RenderSettings& settings);
float specular_highlight(const SurfacePoint& s, const Material& m, const Projector& projector);

// A pixel's radiance in digital numbers before quantisation: `exposure` to full scale 255,
// shot noise from hash_normal(settings.noise_seed, 2 noise_index), `gain`, read noise from
// hash_normal(settings.noise_seed, 2 noise_index + 1); both sensors below start from it.
float noisy_digital_numbers(float radiance, uint64_t noise_index, double exposure, double gain,
                            const RenderSettings& settings);

// The 8-bit value the sensor reads for a pixel's radiance: its digital numbers with the
// settings' exposure and gain, rounded.
uint8_t sensor_response(float radiance, uint64_t noise_index, const RenderSettings& settings);

// The colour camera's 8-bit value of one channel for its linear radiance: its digital
// numbers at `exposure` without gain, then the square-root encoding, rounded.
uint8_t colour_response(float radiance, uint64_t noise_index, double exposure, const RenderSettings& settings);

}  // namespace sgg::detail
