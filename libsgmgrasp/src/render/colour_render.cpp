#include "render/colour_render.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "core/parallel.hpp"
#include "core/rng.hpp"
#include "render/shade_rows.hpp"
#include "render/shadow_map.hpp"

namespace sgg::detail {

namespace {

constexpr int kBandRows = 8;  // rows per parallel shading task
// The room light's map covers the camera's hits between the nearest and the farthest,
// widened by this fraction on each side (as the stereo renderer's maps).
constexpr double kSlabMargin = 0.1;

}  // namespace

// One row's hits, as the stereo renderer gathers them (stereo_render.cpp's ShadeScratch).
struct ColourScratch {
    void resize(int width) {
        const size_t w = size_t(width);
        if (x.size() == w) return;
        x.resize(w);
        triangle.resize(w);
        for (auto* v : {&point_xd, &point_yd, &point_zd, &normal_xd, &normal_yd, &normal_zd}) v->resize(w);
        for (auto* v : {&point_x, &point_y, &point_z, &normal_x, &normal_y, &normal_z, &depth, &texture}) v->resize(w);
        for (auto* v : {&faces_light, &clear}) v->resize(w);
    }
    std::vector<int> x;
    std::vector<uint32_t> triangle;
    std::vector<double> point_xd, point_yd, point_zd, normal_xd, normal_yd, normal_zd;
    std::vector<float> point_x, point_y, point_z, normal_x, normal_y, normal_z, depth;
    std::vector<float> texture;  // the support's texture at the point (1 on the other materials)
    std::vector<uint8_t> faces_light, clear;

    Vec3d point(size_t i) const { return Vec3d(point_xd[i], point_yd[i], point_zd[i]); }
    Vec3d normal(size_t i) const { return Vec3d(normal_xd[i], normal_yd[i], normal_zd[i]); }
    RowPoints points() {
        return {point_xd.data(), point_yd.data(), point_zd.data(), normal_xd.data(), normal_yd.data(),
                normal_zd.data(), point_x.data(), point_y.data(), point_z.data(), normal_x.data(),
                normal_y.data(), normal_z.data(), depth.data(), faces_light.data()};
    }
};

ColourBuffers::ColourBuffers() = default;
ColourBuffers::~ColourBuffers() = default;

void render_colour(const EmbreeScene& scene, const SurfaceMaterials& materials, const ColourCamera& camera,
                   const RenderSettings& settings, ColourBuffers& buffers, ColourImages& out) {
    const Intrinsics& K = camera.intrinsics;
    const size_t n = size_t(K.width) * size_t(K.height);
    out.rgb.assign(3 * n, 0);
    out.depth_gt.assign(n, 0.0f);

    SceneTriangles triangles;
    for (unsigned g = 0; g < scene.geometry_count(); ++g) triangles.add_mesh(scene.geometry(g).mesh, g);
    RasterView view;
    view.origin = camera.position;
    view.fx = K.fx;
    view.fy = K.fy;
    view.cx = K.cx;
    view.cy = K.cy;
    view.width = K.width;
    view.height = K.height;
    VisibilityBuffer& visibility = buffers.visibility;
    rasterize(triangles, view, 0.0, 0.0, settings.threads, visibility, settings.shade_isa);

    // Per triangle: its plane, and its material's colour (the support's: the texture's tint,
    // scaled by the texture at each point: kTexturedAlbedo in the texture table), specular
    // lobe and exponent.
    const size_t triangle_count = triangles.size();
    std::vector<Vec3d> unit_normals(triangle_count);
    std::vector<double> plane_numerators(triangle_count);
    std::vector<float> texture_table(triangle_count);
    std::vector<Vec3f> colours(triangle_count);
    for (size_t t = 0; t < triangle_count; ++t) {
        const unsigned g = triangles.geometry[t];
        const Vec3d& normal = triangles.normal[t];
        unit_normals[t] = normal / normal.norm();
        plane_numerators[t] = unit_normals[t].dot(triangles.a[t]) - unit_normals[t].dot(view.origin);
        const bool textured = materials.textured_support[g];
        texture_table[t] = textured ? kTexturedAlbedo : 1.0f;
        colours[t] = textured ? materials.support.tint : materials.by_geometry[g].colour;
    }

    // The room light's shadow map over the slab of space the camera sees.
    const Vec3d light = settings.second_light_position;
    double w_lo = std::numeric_limits<double>::infinity(), w_hi = 0;
    for (double w : visibility.inv_depth)
        if (w > 0) {
            w_lo = std::min(w_lo, w);
            w_hi = std::max(w_hi, w);
        }
    std::unique_ptr<ShadowMap> room_map;
    if (w_hi > 0) {
        const double z_lo = std::max(kRasterNear * 2, (1.0 - kSlabMargin) / w_hi), z_hi = (1.0 + kSlabMargin) / w_lo;
        Vec3d corners[16];
        int k = 0;
        for (int copy = 0; copy < 2; ++copy)  // the map's hull of 16 corners: this camera's 8, twice
            for (double z : {z_lo, z_hi})
                for (double u : {-1.0, double(K.width)})
                    for (double v : {-1.0, double(K.height)}) corners[k++] = view.origin + z * view.direction(u, v);
        room_map = std::make_unique<ShadowMap>(scene, triangles, light, corners, K, settings.threads,
                                               settings.shade_isa, buffers.room_map);
    }

    std::vector<float>& radiance = buffers.radiance;
    radiance.assign(3 * n, 0.0f);
    std::vector<double> ray_x(size_t(K.width));
    for (int x = 0; x < K.width; ++x) ray_x[size_t(x)] = view.direction(double(x), 0.0).x();
    const float ambient = float(camera.ambient);
    const float light_scale = float(camera.room_light_power) * kReferenceDistance2;
    const int bands = (K.height + kBandRows - 1) / kBandRows;
    const int workers = std::max(1, std::min(settings.threads, bands));
    while (buffers.scratch.size() < size_t(workers)) buffers.scratch.push_back(std::make_unique<ColourScratch>());
    std::atomic<int> next_band{0};
    // A band's pixels depend on nothing but the band: which worker shades it changes no bit.
    parallel_for(workers, workers, [&](int worker) {
        ColourScratch& row = *buffers.scratch[size_t(worker)];
        row.resize(K.width);
        RowRays rays{view.origin, ray_x.data(), 0.0, unit_normals.data(), plane_numerators.data(), light};
        for (int band = next_band++; band < bands; band = next_band++) {
            const int y_end = std::min(K.height, (band + 1) * kBandRows);
            for (int y = band * kBandRows; y < y_end; ++y) {
                rays.ray_y = view.direction(0.0, double(y)).y();
                const size_t row_start = size_t(y) * size_t(K.width);
                size_t hits = 0;
                for (int x = 0; x < K.width; ++x) {
                    const uint32_t t = visibility.triangle[row_start + size_t(x)];
                    row.x[hits] = x;
                    row.triangle[hits] = t;
                    hits += t != kNoTriangle;
                }
                if (hits == 0) continue;  // (with a hit in view the room light's map exists)
                ray_hits_row(rays, row.x.data(), row.triangle.data(), hits, row.points(), settings.shade_isa);
                float* depth = out.depth_gt.data() + row_start;
                for (size_t i = 0; i < hits; ++i) depth[row.x[i]] = row.depth[i];
                room_map->clear_row(row.point_xd.data(), row.point_yd.data(), row.point_zd.data(), row.triangle.data(),
                                    hits, row.clear.data(), settings.shade_isa);
                const AlbedoRow textures{row.point_x.data(), row.point_y.data(), row.point_z.data(), row.triangle.data(),
                                         hits, texture_table.data(), &materials.support, materials.world_from_camera};
                albedo_row(textures, row.texture.data(), settings.shade_isa);
                for (size_t i = 0; i < hits; ++i) {
                    const uint32_t t = row.triangle[i];
                    float irradiance = 0.0f, highlight = 0.0f;
                    if (row.faces_light[i]) {
                        const Vec3d p = row.point(i), normal = row.normal(i);
                        const Vec3d to_light = light - p;
                        const double distance = to_light.norm();
                        const double cosine = normal.dot(to_light) / distance;
                        if (cosine > 0 && (row.clear[i] || room_map->lit(p, normal, t))) {
                            const float power = light_scale / float(distance * distance);
                            irradiance = power * float(cosine);
                            const Material& m = materials.by_geometry[triangles.geometry[t]];
                            if (m.specular > kMinSpecular) {
                                const Vec3f l = (to_light / distance).cast<float>();
                                const Vec3f v = (view.origin - p).normalized().cast<float>();
                                const Vec3f h = (l + v).normalized();
                                const Vec3f nf = normal.cast<float>();
                                highlight = m.specular * power * std::pow(std::max(0.0f, nf.dot(h)), m.specular_exponent);
                            }
                        }
                    }
                    const Vec3f c = row.texture[i] * colours[t];
                    float* pixel = radiance.data() + 3 * (row_start + size_t(row.x[i]));
                    for (int channel = 0; channel < 3; ++channel)
                        pixel[channel] = c[channel] * (ambient + irradiance) + highlight;
                }
            }
        }
    });
    const size_t band_values = 3 * size_t(kBandRows) * size_t(K.width);
    const int value_bands = int((3 * n + band_values - 1) / band_values);
    parallel_for(value_bands, settings.threads, [&](int band) {
        const size_t begin = size_t(band) * band_values, end = std::min(3 * n, begin + band_values);
        colour_response_row(radiance.data() + begin, begin, end - begin, camera.exposure, settings,
                            out.rgb.data() + begin, settings.shade_isa);
    });
}

}  // namespace sgg::detail
