#include "render/shading.hpp"

#include <algorithm>
#include <cmath>

#include "core/rng.hpp"

namespace sgg::detail {

float surface_albedo(const SurfacePoint& s, const SurfaceMaterials& materials) {
    const unsigned g = s.geometry;
    if (!materials.textured_support[g]) return materials.by_geometry[g].albedo;
    const Vec3f w = materials.world_from_camera * s.point;
    return materials.support.at(w.x(), w.y());
}

namespace {

// The projector's light at p: its direction (unit) and irradiance, normalised so that a lit
// dot at kReferenceDistanceM facing the projector gets `power`.
struct ProjectorLight {
    Vec3f direction;
    float irradiance;
};

ProjectorLight projector_light(const Vec3f& p, float pattern, const Projector& projector) {
    const Vec3f to_proj = projector.position() - p;
    const float dist2 = to_proj.squaredNorm();
    return {to_proj / std::sqrt(dist2), float(projector.power()) * pattern * kReferenceDistance2 / dist2};
}

}  // namespace

float diffuse_radiance(const SurfacePoint& s, float albedo, const Projector& projector,
                       const RenderSettings& settings) {
    float projector_term = 0.0f;
    if (s.pattern > 0) {
        const ProjectorLight light = projector_light(s.point, s.pattern, projector);
        projector_term = light.irradiance * std::max(0.0f, s.normal.dot(light.direction));
    }
    float second = 0.0f;
    if (s.second_cosine > 0) {
        const float dist2 = (settings.second_light_position.cast<float>() - s.point).squaredNorm();
        second = float(settings.second_light_power) * s.second_cosine * kReferenceDistance2 / dist2;
    }
    return albedo * (float(settings.ambient) + projector_term + second);
}

float specular_highlight(const SurfacePoint& s, const Material& m, const Projector& projector) {
    if (!(s.pattern > 0) || !(m.specular > kMinSpecular)) return 0.0f;
    const ProjectorLight light = projector_light(s.point, s.pattern, projector);
    const Vec3f h = (light.direction + s.view).normalized();
    return m.specular * light.irradiance * std::pow(std::max(0.0f, s.normal.dot(h)), m.specular_exponent);
}

float surface_radiance(const SurfacePoint& s, const SurfaceMaterials& materials, const Projector& projector,
                       const RenderSettings& settings) {
    return diffuse_radiance(s, surface_albedo(s, materials), projector, settings) +
           specular_highlight(s, materials.by_geometry[s.geometry], projector);
}

float noisy_digital_numbers(float radiance, uint64_t noise_index, double exposure, double gain,
                            const RenderSettings& settings) {
    const float signal = float(exposure) * 255.0f * radiance;
    float dn = signal;
    if (settings.shot_noise > 0)
        dn += float(settings.shot_noise) * std::sqrt(std::max(0.0f, signal)) *
              hash_normal(settings.noise_seed, 2 * noise_index);
    dn *= float(gain);
    if (settings.read_noise > 0) dn += float(settings.read_noise) * hash_normal(settings.noise_seed, 2 * noise_index + 1);
    return dn;
}

uint8_t sensor_response(float radiance, uint64_t noise_index, const RenderSettings& settings) {
    const float dn = noisy_digital_numbers(radiance, noise_index, settings.exposure, settings.gain, settings);
    return uint8_t(std::clamp(dn + 0.5f, 0.0f, 255.0f));  // round to nearest, 8-bit quantisation
}

uint8_t colour_response(float radiance, uint64_t noise_index, double exposure, const RenderSettings& settings) {
    // No gain (x 1 is exact): the colour camera's exposure stands for it.
    const float dn = noisy_digital_numbers(radiance, noise_index, exposure, 1.0, settings);
    const float linear = std::clamp(dn / 255.0f, 0.0f, 1.0f);
    return uint8_t(255.0f * std::sqrt(linear) + 0.5f);
}

}  // namespace sgg::detail
