#include "render/stereo_render.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>

#include "core/parallel.hpp"
#include "render/raster.hpp"
#include "core/ray_triangle.hpp"
#include "core/rng.hpp"
#include "render/shade_rows.hpp"
#include "render/shadow_map.hpp"

namespace sgg::detail {

namespace {

constexpr int kBandRows = 8;  // rows per parallel shading task
// The depth range the shadow maps cover: the centre samples' hits, widened by this
// fraction on each side for the hits that only supersampling sees.
constexpr double kSlabMargin = 0.1;

}  // namespace

// One row's pixels that see a triangle, gathered so that each shading step below runs as a
// short loop over them: the divisions and lookups of neighbouring pixels then overlap, which
// one long per-pixel body with its branches did not allow. A shading worker's scratch, kept
// in RenderBuffers between renders.
struct ShadeScratch {
    void resize(int width) {
        const size_t w = size_t(width);
        if (x.size() == w) return;
        x.resize(w);
        columns.resize(w);
        for (size_t i = 0; i < w; ++i) columns[i] = int(i);
        triangle.resize(w);
        for (auto* v : {&point_xd, &point_yd, &point_zd, &normal_xd, &normal_yd, &normal_zd}) v->resize(w);
        for (auto* v : {&point_x, &point_y, &point_z, &normal_x, &normal_y, &normal_z, &depth, &pattern,
                        &second_cosine, &albedo, &radiance})
            v->resize(w);
        for (auto* v : {&faces_projector, &clear}) v->resize(w);
        for (auto* v : {&shiny_x, &shiny_y, &shiny_z, &shiny_nx, &shiny_ny, &shiny_nz, &shiny_pattern,
                        &shiny_specular, &shiny_exponent, &highlight})
            v->resize(w);
        shiny_ray_x.resize(w);
        shiny_hit.resize(w);
    }
    std::vector<int> x;
    std::vector<int> columns;  // 0, 1, ..., width - 1: the hits of a row that sees a triangle everywhere
    std::vector<uint32_t> triangle;
    // The point and its unit normal facing the camera, in double for the shadow tests...
    std::vector<double> point_xd, point_yd, point_zd, normal_xd, normal_yd, normal_zd;
    // ... and in float for the shading; the depth.
    std::vector<float> point_x, point_y, point_z, normal_x, normal_y, normal_z, depth;
    std::vector<float> pattern, second_cosine, albedo, radiance;
    // The lit hits on specular materials (HighlightRow) and their highlights.
    std::vector<float> shiny_x, shiny_y, shiny_z, shiny_nx, shiny_ny, shiny_nz, shiny_pattern, shiny_specular,
        shiny_exponent, highlight;
    std::vector<double> shiny_ray_x;
    std::vector<size_t> shiny_hit;
    std::vector<uint8_t> faces_projector;  // the point's normal faces the projector
    std::vector<uint8_t> clear;  // a light's shadow map shows the hit clear (ShadowMap::clear_row)

    Vec3d point(size_t i) const { return Vec3d(point_xd[i], point_yd[i], point_zd[i]); }
    Vec3d normal(size_t i) const { return Vec3d(normal_xd[i], normal_yd[i], normal_zd[i]); }
    RowPoints points() {
        return {point_xd.data(), point_yd.data(), point_zd.data(), normal_xd.data(), normal_yd.data(),
                normal_zd.data(), point_x.data(), point_y.data(), point_z.data(), normal_x.data(),
                normal_y.data(), normal_z.data(), depth.data(), faces_projector.data()};
    }
};

// The render of one view (StereoRender, render_stereo).
class StereoRenderer {
public:
    StereoRenderer(const EmbreeScene& scene, const SurfaceMaterials& materials,
                   const Projector& projector, const RenderSettings& settings, RenderBuffers& buffers)
        : scene_(scene), materials_(materials), projector_(projector), s_(settings), buffers_(buffers) {
        for (unsigned g = 0; g < scene.geometry_count(); ++g) triangles_.add_mesh(scene.geometry(g).mesh, g);
        const auto& K = s_.intrinsics;
        for (int c = 0; c < 2; ++c) {
            views_[c].origin = Vec3d(c == 0 ? 0.0 : K.baseline, 0, 0);
            views_[c].fx = K.fx;
            views_[c].fy = K.fy;
            views_[c].cx = K.cx;
            views_[c].cy = K.cy;
            views_[c].width = K.width;
            views_[c].height = K.height;
        }
        unit_normals_.resize(triangles_.size());
        instances_.resize(triangles_.size());
        triangle_albedo_.resize(triangles_.size());
        highlight_.resize(triangles_.size());
        for (auto& numerators : plane_numerators_) numerators.resize(triangles_.size());
        for (size_t t = 0; t < triangles_.size(); ++t) {
            const unsigned g = triangles_.geometry[t];
            const Material& material = materials_.by_geometry[g];
            instances_[t] = uint8_t(scene_.instance_of(g));
            triangle_albedo_[t] = materials_.textured_support[g] ? kTexturedAlbedo : material.albedo;
            highlight_[t] = material.specular > kMinSpecular;
            any_highlight_ = any_highlight_ || highlight_[t];
            const Vec3d& n = triangles_.normal[t];
            unit_normals_[t] = n / n.norm();  // the rasteriser drew no degenerate triangle
            const double plane_offset = unit_normals_[t].dot(triangles_.a[t]);
            for (int c = 0; c < 2; ++c) plane_numerators_[c][t] = plane_offset - unit_normals_[t].dot(views_[c].origin);
        }
    }

    // Both steps below, with the left camera's depth and mask written during its first
    // shading pass, which finds the same hits.
    void render(StereoImages& out) {
        rasterize_views(out);
        shade_images(out, true);
    }

    // The first step: both cameras' centre visibility, and the ground-truth depth and mask
    // sized but not yet written.
    void rasterize_views(StereoImages& out) {
        const auto& K = s_.intrinsics;
        const size_t n = size_t(K.width) * size_t(K.height);
        // Sized only: the left camera's shading pass writes every pixel of them (shade_pass).
        out.depth_gt.resize(n);
        out.mask.resize(n);
        for (int c = 0; c < 2; ++c)
            rasterize(triangles_, views_[c], 0.0, 0.0, s_.threads, buffers_.centre[c], s_.shade_isa);
    }

    // The left camera's depth and mask from its centre visibility (the view's geometry),
    // for a caller that decides from them whether it wants the images.
    void write_geometry(StereoImages& out) const {
        shade_pass(0, buffers_.centre[0], 0.0, 0.0, nullptr, false, &out);
    }

    // The second step: the lights' shadow maps, the stereo pair's radiance and the sensor's
    // response to it; with `with_geometry` also the left depth and mask.
    void shade_images(StereoImages& out, bool with_geometry) {
        const auto& K = s_.intrinsics;
        const size_t n = size_t(K.width) * size_t(K.height);
        out.left.resize(n);  // every pixel written by the sensor's response below
        out.right.resize(n);
        VisibilityBuffer (&centre)[2] = buffers_.centre;
        build_shadow_maps(centre);

        std::vector<float> (&radiance)[2] = buffers_.radiance;
        const int ss = s_.supersampling;
        for (int c = 0; c < 2; ++c) {
            StereoImages* geometry = with_geometry && c == 0 ? &out : nullptr;
            radiance[c].resize(n);  // every pixel written by the first pass (shade_pass)
            if (ss == 1) {
                shade_pass(c, centre[c], 0.0, 0.0, radiance[c].data(), true, geometry);
                continue;
            }
            // The centre samples give depth and mask; the radiance is the mean over a
            // stratified ss x ss grid inside the pixel.
            if (geometry) shade_pass(c, centre[c], 0.0, 0.0, nullptr, false, geometry);
            VisibilityBuffer& pass = buffers_.supersample;
            for (int sy = 0; sy < ss; ++sy)
                for (int sx = 0; sx < ss; ++sx) {
                    const double ox = (double(sx) + 0.5) / double(ss) - 0.5, oy = (double(sy) + 0.5) / double(ss) - 0.5;
                    rasterize(triangles_, views_[c], ox, oy, s_.threads, pass, s_.shade_isa);
                    shade_pass(c, pass, ox, oy, radiance[c].data(), sx == 0 && sy == 0, nullptr);
                }
            for (float& r : radiance[c]) r /= float(ss * ss);
        }
        const size_t band_pixels = size_t(kBandRows) * size_t(K.width);
        const int bands = int((n + band_pixels - 1) / band_pixels);
        parallel_for(2 * bands, s_.threads, [&](int task) {
            const int c = task / bands;
            uint8_t* image = c == 0 ? out.left.data() : out.right.data();
            const uint64_t base = uint64_t(c) * uint64_t(n);
            const size_t begin = size_t(task % bands) * band_pixels;
            const size_t end = std::min(n, begin + band_pixels);
            sensor_response_row(radiance[c].data() + begin, base + begin, end - begin, s_, image + begin, s_.shade_isa);
        });
    }

private:
    // The slab of space both cameras see, between the nearest and the farthest hit of
    // their centre samples (widened), as 16 corners: the image corners of each camera at
    // the two depths. The lights' maps cover it.
    void build_shadow_maps(const VisibilityBuffer (&centre)[2]) {
        double w_lo = std::numeric_limits<double>::infinity(), w_hi = 0;  // inverse depths
        for (const auto& buffer : centre)
            for (double w : buffer.inv_depth)
                if (w > 0) {
                    w_lo = std::min(w_lo, w);
                    w_hi = std::max(w_hi, w);
                }
        if (!(w_hi > 0)) return;  // nothing in view
        double z_lo = 1.0 / w_hi, z_hi = 1.0 / w_lo;
        z_lo = std::max(kRasterNear * 2, z_lo * (1.0 - kSlabMargin));
        z_hi *= 1.0 + kSlabMargin;
        const auto& K = s_.intrinsics;
        Vec3d corners[16];
        int k = 0;
        for (int c = 0; c < 2; ++c)
            for (double z : {z_lo, z_hi})
                for (double u : {-1.0, double(K.width)})
                    for (double v : {-1.0, double(K.height)}) corners[k++] = views_[c].origin + z * views_[c].direction(u, v);
        projector_map_ = std::make_unique<ShadowMap>(scene_, triangles_, projector_.position().cast<double>(), corners, K,
                                                     s_.threads, s_.shade_isa, buffers_.projector_map);
        if (s_.second_light)
            second_map_ = std::make_unique<ShadowMap>(scene_, triangles_, s_.second_light_position, corners, K, s_.threads,
                                                      s_.shade_isa, buffers_.second_map);
    }

    // Adds the radiance of every sample of one rasterised pass of camera c to `radiance`
    // (where given), and writes the left camera's depth and mask (with `out`). The first
    // pass writes every pixel, 0 where nothing is hit, into a buffer that is sized but not
    // cleared (0 + r is r for these non-negative radiances); the later ones add.
    void shade_pass(int c, const VisibilityBuffer& vis, double ox, double oy, float* radiance, bool first_pass,
                    StereoImages* out) const {
        const auto& K = s_.intrinsics;
        // A ray's x and y depend only on the column and the row: each is divided out once
        // (the same quotients RasterView::direction computes).
        const RasterView& view = views_[c];
        std::vector<double> ray_x(size_t(K.width));
        for (int x = 0; x < K.width; ++x) ray_x[size_t(x)] = view.direction(double(x) + ox, 0.0).x();
        RowRays rays{view.origin, ray_x.data(), 0.0, unit_normals_.data(), plane_numerators_[c].data(),
                     projector_.position().cast<double>()};
        // Each worker takes the next band when it is free and shades it in its own scratch. A
        // band's pixels depend on nothing but the band, so which worker shades it changes no bit.
        const int bands = (K.height + kBandRows - 1) / kBandRows;
        const int workers = std::max(1, std::min(s_.threads, bands));
        while (buffers_.shade_scratch.size() < size_t(workers))
            buffers_.shade_scratch.push_back(std::make_unique<ShadeScratch>());
        std::atomic<int> next_band{0};
        parallel_for(workers, workers, [&](int worker) {
            ShadeScratch& row = *buffers_.shade_scratch[size_t(worker)];
            row.resize(K.width);
            RowRays row_rays = rays;
            for (int band = next_band++; band < bands; band = next_band++) {
                const int y_end = std::min(K.height, (band + 1) * kBandRows);
                for (int y = band * kBandRows; y < y_end; ++y) {
                    row_rays.ray_y = view.direction(0.0, double(y) + oy).y();
                    const size_t row_start = size_t(y) * size_t(K.width);
                    // The pixels whose ray hits a triangle (nothing hit: black, depth 0, mask 0),
                    // and where each ray meets its triangle. Most rows see a triangle at every
                    // pixel (the support fills the view): their hits are the row itself, read
                    // in place.
                    const uint32_t* row_triangles = vis.triangle.data() + row_start;
                    const bool full = std::find(row_triangles, row_triangles + K.width, kNoTriangle) ==
                                      row_triangles + K.width;
                    size_t hits = size_t(K.width);
                    const int* x = row.columns.data();
                    const uint32_t* triangle = row_triangles;
                    if (!full) {
                        hits = 0;
                        for (int column = 0; column < K.width; ++column) {
                            const uint32_t t = row_triangles[column];
                            row.x[hits] = column;  // hits <= column: inside the row, overwritten unless t is a hit
                            row.triangle[hits] = t;
                            hits += t != kNoTriangle;
                        }
                        x = row.x.data();
                        triangle = row.triangle.data();
                    }
                    ray_hits_row(row_rays, x, triangle, hits, row.points(), s_.shade_isa);
                    if (out) {
                        float* depth = out->depth_gt.data() + row_start;
                        uint8_t* mask = out->mask.data() + row_start;
                        const uint8_t* instances = instances_.data();
                        if (full) {
                            std::copy_n(row.depth.data(), hits, depth);
                            for (size_t i = 0; i < hits; ++i) mask[i] = instances[triangle[i]];
                        } else {
                            std::fill_n(depth, K.width, 0.0f);  // nothing hit: depth 0, mask 0
                            std::fill_n(mask, K.width, uint8_t(0));
                            for (size_t i = 0; i < hits; ++i) {
                                depth[x[i]] = row.depth[i];
                                mask[x[i]] = instances[triangle[i]];
                            }
                        }
                    }
                    if (!radiance) continue;
                    // The projector's pattern at each point, then where the point faces away from
                    // the projector or lies in the shadow of something nearer to it.
                    pattern_row(projector_, row.point_x.data(), row.point_y.data(), row.point_z.data(), hits,
                                row.pattern.data(), s_.shade_isa);
                    if (projector_map_) {
                        projector_map_->clear_row(row.point_xd.data(), row.point_yd.data(), row.point_zd.data(),
                                                  triangle, hits, row.clear.data(), s_.shade_isa);
                        // A dot is dark where the point faces away from the projector, or where the
                        // map does not show it clear and the exact test finds it in shadow. The
                        // first is a select (the dots fall at random, a branch on them would not
                        // be predicted); the exact test is rare.
                        for (size_t i = 0; i < hits; ++i) {
                            float pattern = row.pattern[i];
                            if (row.faces_projector[i] && !row.clear[i] && pattern > 0 &&
                                !projector_map_->lit(row.point(i), row.normal(i), triangle[i]))
                                pattern = 0.0f;
                            row.pattern[i] = !row.faces_projector[i] && pattern > 0 ? 0.0f : pattern;
                        }
                    } else {
                        for (size_t i = 0; i < hits; ++i)
                            if (row.pattern[i] > 0) row.pattern[i] = 0.0f;
                    }
                    // The room light's cosine where it reaches the point.
                    std::fill_n(row.second_cosine.begin(), hits, 0.0f);
                    if (s_.second_light) {
                        if (second_map_)
                            second_map_->clear_row(row.point_xd.data(), row.point_yd.data(), row.point_zd.data(),
                                                   triangle, hits, row.clear.data(), s_.shade_isa);
                        for (size_t i = 0; i < hits; ++i) {
                            const Vec3d p = row.point(i), n = row.normal(i);
                            const Vec3d to_light = s_.second_light_position - p;
                            const double cosine = n.dot(to_light) / to_light.norm();
                            if (cosine > 0 && second_map_ && (row.clear[i] || second_map_->lit(p, n, triangle[i])))
                                row.second_cosine[i] = float(cosine);
                        }
                    }
                    // The albedo: the material's, or the support's texture at the point's world x, y.
                    const AlbedoRow albedos{row.point_x.data(), row.point_y.data(), row.point_z.data(), triangle,
                                            hits, triangle_albedo_.data(), &materials_.support,
                                            materials_.world_from_camera};
                    albedo_row(albedos, row.albedo.data(), s_.shade_isa);
                    const SurfaceRow surfaces{row.point_x.data(), row.point_y.data(), row.point_z.data(),
                                              row.normal_x.data(), row.normal_y.data(), row.normal_z.data(),
                                              row.pattern.data(), row.second_cosine.data(), row.albedo.data(), hits};
                    diffuse_radiance_row(surfaces, projector_, s_, row.radiance.data(), s_.shade_isa);
                    // Only specular materials have a highlight, and only where the dots reach.
                    size_t shiny = 0;
                    for (size_t i = 0; i < hits && any_highlight_; ++i) {
                        if (!highlight_[triangle[i]] || !(row.pattern[i] > 0)) continue;
                        const Material& m = materials_.by_geometry[triangles_.geometry[triangle[i]]];
                        row.shiny_x[shiny] = row.point_x[i];
                        row.shiny_y[shiny] = row.point_y[i];
                        row.shiny_z[shiny] = row.point_z[i];
                        row.shiny_nx[shiny] = row.normal_x[i];
                        row.shiny_ny[shiny] = row.normal_y[i];
                        row.shiny_nz[shiny] = row.normal_z[i];
                        row.shiny_ray_x[shiny] = ray_x[size_t(x[i])];
                        row.shiny_pattern[shiny] = row.pattern[i];
                        row.shiny_specular[shiny] = m.specular;
                        row.shiny_exponent[shiny] = m.specular_exponent;
                        row.shiny_hit[shiny++] = i;
                    }
                    if (shiny) {
                        const HighlightRow highlights{row.shiny_x.data(),       row.shiny_y.data(),
                                                      row.shiny_z.data(),       row.shiny_nx.data(),
                                                      row.shiny_ny.data(),      row.shiny_nz.data(),
                                                      row.shiny_ray_x.data(),   row_rays.ray_y,
                                                      row.shiny_pattern.data(), row.shiny_specular.data(),
                                                      row.shiny_exponent.data(), shiny};
                        specular_row(highlights, projector_, row.highlight.data(), s_.shade_isa);
                        for (size_t k = 0; k < shiny; ++k) row.radiance[row.shiny_hit[k]] += row.highlight[k];
                    }
                    float* pixels = radiance + row_start;
                    const float* hit_radiance = row.radiance.data();
                    if (first_pass && full) {
                        std::copy_n(hit_radiance, hits, pixels);
                    } else if (first_pass) {
                        std::fill_n(pixels, K.width, 0.0f);  // nothing hit: black
                        for (size_t i = 0; i < hits; ++i) pixels[x[i]] = hit_radiance[i];
                    }
                    else
                        for (size_t i = 0; i < hits; ++i) pixels[x[i]] += hit_radiance[i];
                }
            }
        });
    }

    const EmbreeScene& scene_;
    const SurfaceMaterials& materials_;
    const Projector& projector_;
    const RenderSettings& s_;
    SceneTriangles triangles_;
    std::vector<Vec3d> unit_normals_;             // per triangle
    std::vector<uint8_t> instances_;              // per triangle: its object's mask label
    // What the shading needs of each triangle's material, looked up once per triangle: its
    // albedo (kTexturedAlbedo: the support's texture), whether it is specular (above
    // kMinSpecular), and whether any is.
    std::vector<float> triangle_albedo_;
    std::vector<uint8_t> highlight_;
    bool any_highlight_ = false;
    std::vector<double> plane_numerators_[2];     // per camera and triangle: n.a - n.origin, a a vertex
    RasterView views_[2];
    RenderBuffers& buffers_;
    std::unique_ptr<ShadowMap> projector_map_, second_map_;
};

RenderBuffers::RenderBuffers() = default;
RenderBuffers::~RenderBuffers() = default;

void render_stereo(const EmbreeScene& scene, const SurfaceMaterials& materials, const Projector& projector,
                   const RenderSettings& settings, RenderBuffers& buffers, StereoImages& out) {
    StereoRenderer(scene, materials, projector, settings, buffers).render(out);
}

StereoRender::StereoRender(const EmbreeScene& scene, const SurfaceMaterials& materials, const Projector& projector,
                           const RenderSettings& settings, RenderBuffers& buffers)
    : renderer_(std::make_unique<StereoRenderer>(scene, materials, projector, settings, buffers)) {}

StereoRender::~StereoRender() = default;

void StereoRender::geometry(StereoImages& out) {
    renderer_->rasterize_views(out);
    renderer_->write_geometry(out);
}

void StereoRender::images(StereoImages& out) { renderer_->shade_images(out, false); }

void render_stereo(const EmbreeScene& scene, const SurfaceMaterials& materials,
                   const Projector& projector, const RenderSettings& settings, StereoImages& out) {
    RenderBuffers buffers;
    render_stereo(scene, materials, projector, settings, buffers, out);
}

}  // namespace sgg::detail
