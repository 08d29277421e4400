// The colour camera: the RGB image of a view's scene from a camera whose axes are the left
// camera's, centred at its own position (a RealSense's RGB sensor beside the left imager, or
// the left camera itself, as on an rc_visard colour model), behind an IR-cut filter: lit by
// the ambient light and the room light (the one above and beside the camera that the IR
// images' second light also is, with its shadows), never by the projector's dots. Each
// material's colour is its linear RGB reflectance (Material::colour; the support's texture
// times SupportTexture::tint), with the highlight of the specular ones. The sensor adds the
// shot and read noise of the IR sensor in linear digital numbers, from its own counter-based
// stream, and encodes each channel with a square root (sRGB-like, and exact in IEEE
// arithmetic). The ray hits, texture and shadow tests are the stereo renderer's rows, the
// rest scalar: the image is the same bytes for any thread count and on any x86-64 CPU.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/camera.hpp"
#include "core/ray_scene.hpp"
#include "render/raster.hpp"
#include "render/shading.hpp"

namespace sgg::detail {

struct ColourCamera {
    Intrinsics intrinsics;            // its image (baseline unread)
    Vec3d position = Vec3d::Zero();   // its centre in the left camera frame
    double ambient = 0.25;            // the room's diffuse light
    double room_light_power = 6.0;    // irradiance of the room light at kReferenceDistanceM
    double exposure = 1.0;            // linear radiance to full scale (255)
};

struct ColourImages {
    std::vector<uint8_t> rgb;    // W*H*3, row-major, red first
    std::vector<float> depth_gt; // W*H, metres along its optical axis, 0 where nothing is hit
};

struct ColourScratch;  // a shading worker's row (colour_render.cpp)

// The colour render's buffers, kept between renders like RenderBuffers.
struct ColourBuffers {
    ColourBuffers();
    ~ColourBuffers();
    VisibilityBuffer visibility, room_map;
    std::vector<float> radiance;                          // W*H*3, linear
    std::vector<std::unique_ptr<ColourScratch>> scratch;  // one per worker
};

// settings: the view's (its room light at second_light_position, the noise, threads and ISA),
// with noise_seed the colour sensor's own.
void render_colour(const EmbreeScene& scene, const SurfaceMaterials& materials, const ColourCamera& camera,
                   const RenderSettings& settings, ColourBuffers& buffers, ColourImages& out);


}  // namespace sgg::detail
