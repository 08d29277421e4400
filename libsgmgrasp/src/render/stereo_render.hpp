// Stereo rendering: the rectified left/right images a stereo sensor with a random-dot
// projector sees (projector shadows included: a point is lit only where nothing lies
// between it and the projector), the ground-truth depth and the instance mask of the left
// camera, and the sensor's noise and 8-bit quantisation. Primary visibility is rasterised
// (raster.hpp) for both cameras from one triangle list; the shadows come from a shadow map
// per light with exact tests where it is ambiguous (stereo_render.cpp). Every pixel depends only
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
#include "render/shading.hpp"
#include "scene/scene.hpp"

namespace sgg::detail {

struct StereoImages {
    std::vector<uint8_t> left, right;   // W*H, row-major
    std::vector<float> depth_gt;        // W*H, metres along the optical axis, 0 = no hit
    std::vector<uint8_t> mask;          // W*H instance ids
};

// The per-pixel buffers of a render (visibility of both cameras and of the supersamples,
// the shadow maps, the radiance). A caller that renders many samples keeps one and passes
// it to every render: allocated afresh each time, these few megabytes went back to the
// kernel on every free and came back as page faults on every sample. Their contents
// between renders mean nothing; every render overwrites what it reads.
struct ShadeScratch;  // a shading worker's rows (stereo_render.cpp)

struct RenderBuffers {
    RenderBuffers();
    ~RenderBuffers();
    VisibilityBuffer centre[2], supersample, projector_map, second_map;
    std::vector<float> radiance[2];
    std::vector<std::unique_ptr<ShadeScratch>> shade_scratch;  // one per shading worker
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
