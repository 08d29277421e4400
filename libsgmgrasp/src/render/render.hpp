// Stereo rendering: the rectified left/right images a stereo sensor with a random-dot
// projector sees (projector shadows included: a point is lit only where nothing lies
// between it and the projector), the ground-truth depth and the instance mask of the left
// camera, and the sensor's noise and 8-bit quantisation. Primary visibility is rasterised
// (raster.hpp) for both cameras from one triangle list; the shadows come from a shadow map
// per light with exact tests where it is ambiguous (render.cpp). Every pixel depends only
// on its own samples and its counter-based noise, and every geometric value is the
// library's own arithmetic, so the images are identical for any thread count and on any
// x86-64 CPU.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/camera.hpp"
#include "core/ray_scene.hpp"
#include "core/isa.hpp"
#include "render/projector.hpp"
#include "render/raster.hpp"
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
    double shot_noise = 0.3;   // std = shot_noise * sqrt(signal in DN)
    double read_noise = 1.0;   // std in DN
    int supersampling = 1;     // rays per pixel side
    int threads = 1;
    uint64_t noise_seed = 0;
    ShadeIsa shade_isa = ShadeIsa::kScalar;
};

// What the shader needs per Embree geometry id.
struct SurfaceMaterials {
    std::vector<Material> by_geometry;     // index = geometry id
    std::vector<bool> textured_support;    // geometry uses the support texture
    const SupportTexture* support = nullptr;  // for geometries with textured_support
    Eigen::Affine3f world_from_camera = Eigen::Affine3f::Identity();  // texture lookups
};

struct StereoImages {
    std::vector<uint8_t> left, right;   // W*H, row-major
    std::vector<float> depth_gt;        // W*H, metres along the optical axis, 0 = no hit
    std::vector<uint8_t> mask;          // W*H instance ids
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

// The 8-bit value the sensor reads for a pixel's radiance: exposure, shot and read noise
// from a counter-based hash of (settings.noise_seed, noise_index), gain, rounding.
uint8_t sensor_response(float radiance, uint64_t noise_index, const RenderSettings& settings);

// The per-pixel buffers of a render (visibility of both cameras and of the supersamples,
// the shadow maps, the radiance). A caller that renders many samples keeps one and passes
// it to every render: allocated afresh each time, these few megabytes went back to the
// kernel on every free and came back as page faults on every sample. Their contents
// between renders mean nothing; every render overwrites what it reads.
struct RenderBuffers {
    VisibilityBuffer centre[2], supersample, projector_map, second_map;
    std::vector<float> radiance[2];
};

void render_stereo(const EmbreeScene& scene, const SurfaceMaterials& materials, const Projector& projector,
                   const RenderSettings& settings, RenderBuffers& buffers, StereoImages& out);

// The same with buffers of its own, for a single render.
void render_stereo(const EmbreeScene& scene, const SurfaceMaterials& materials,
                   const Projector& projector, const RenderSettings& settings, StereoImages& out);

class StereoRenderer;

// render_stereo in two steps, for a caller that may not want a view's images once it has
// seen its geometry: geometry() rasterises both cameras and writes depth_gt and mask;
// images(), if called, then writes left and right. Together they write what render_stereo
// writes, byte for byte. The arguments must outlive this object.
class StereoRender {
public:
    StereoRender(const EmbreeScene& scene, const SurfaceMaterials& materials, const Projector& projector,
                 const RenderSettings& settings, RenderBuffers& buffers);
    ~StereoRender();
    StereoRender(const StereoRender&) = delete;
    StereoRender& operator=(const StereoRender&) = delete;
    void geometry(StereoImages& out);
    void images(StereoImages& out);  // after geometry(out)

private:
    std::unique_ptr<StereoRenderer> renderer_;
};

}  // namespace sgg::detail
