// The renderer's row kernels (shade_rows.hpp): the AVX2 and AVX-512 rows must give exactly the
// bits of the scalar functions they vectorise, on inputs that reach every branch (outside the
// projector's field, behind it, clamped albedo and sensor values, negative coordinates,
// lengths that leave a scalar tail), and whole renders must not depend on which rows ran.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "core/isa.hpp"
#include "render_fixtures.hpp"
#include "core/rng.hpp"
#include "render/shade_rows.hpp"

using namespace sgg::detail;
using namespace sgg::render_fixtures;

namespace {

bool bits_equal(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// The vector rows this CPU runs, each compared with the scalar rows.
std::vector<ShadeIsa> vector_isas() {
    std::vector<ShadeIsa> isas;
    if (cpu_supports(CpuIsa::kAvx2)) isas.push_back(ShadeIsa::kAvx2);
    if (cpu_supports(CpuIsa::kAvx512)) isas.push_back(ShadeIsa::kAvx512);
    return isas;
}

const char* name(ShadeIsa isa) { return isa == ShadeIsa::kAvx2 ? "avx2" : isa == ShadeIsa::kAvx512 ? "avx512" : "scalar"; }

#define REQUIRE_VECTOR_ROWS() \
    if (vector_isas().empty()) GTEST_SKIP() << "CPU without AVX2: the vector rows were not compared"

}  // namespace

TEST(ShadeRows, AlbedoRowMatchesTheMaterialsAndTheTextureBitForBit) {
    REQUIRE_VECTOR_ROWS();
    Rng rng(11);
    // Four triangles: two with a material's albedo, two textured.
    const std::vector<float> triangle_albedo = {0.3f, kTexturedAlbedo, 0.75f, kTexturedAlbedo};
    for (int t = 0; t < 6; ++t) {
        SupportTexture texture;
        texture.albedo = float(rng.uniform(0.05, 0.95));
        texture.contrast = t == 0 ? 2.5f : float(rng.uniform(0.0, 0.5));  // 2.5: the clamp at 0 and 1 is reached
        texture.cell_m = float(rng.uniform(0.005, 0.05));
        texture.set_seed(rng.next_u64());
        // A camera looking down from 0.6 m, turned about its axis (t = 0: the identity).
        Eigen::Affine3f world_from_camera = Eigen::Affine3f::Identity();
        if (t > 0)
            world_from_camera = Eigen::Translation3f(float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), 0.6f) *
                                Eigen::AngleAxisf(float(rng.uniform(0, 6.28)), Eigen::Vector3f::UnitZ()) *
                                Eigen::AngleAxisf(3.14159f, Eigen::Vector3f::UnitX());
        const size_t n = 1000 + size_t(t);  // a tail of 0..5 after the 8-wide steps
        std::vector<float> x(n), y(n), z(n, 0.6f);
        std::vector<uint32_t> triangle(n);
        for (size_t i = 0; i < n; ++i) {
            const double reach = i % 3 == 0 ? 40.0 : 1.0;  // far from the origin: the lattice wraps
            x[i] = float(rng.uniform(-reach, reach));
            y[i] = float(rng.uniform(-reach, reach));
            triangle[i] = uint32_t(i / 8 % 3 == 0 ? rng.uniform_int(0, 3) : (i / 8) % 4);  // runs and mixtures
        }
        if (t >= 3)  // an image row: neighbours mostly in one lattice cell, now and then across an edge
            for (size_t i = 0; i < n; ++i) {
                x[i] = float(-0.3 + double(i) * texture.cell_m / 7.0);
                y[i] = float(0.2 + double(i) * texture.cell_m / 40.0);
            }
        x[0] = y[0] = 0.0f;
        x[1] = -0.0f;
        triangle[0] = triangle[1] = 1;
        std::vector<float> scalar(n), vector(n);
        const AlbedoRow row{x.data(), y.data(), z.data(), triangle.data(), n, triangle_albedo.data(), &texture,
                            world_from_camera};
        albedo_row(row, scalar.data(), ShadeIsa::kScalar);
        for (ShadeIsa isa : vector_isas()) {
            albedo_row(row, vector.data(), isa);
            EXPECT_TRUE(bits_equal(scalar, vector)) << "texture " << t << ", " << name(isa);
        }
        size_t clamped = 0;
        for (size_t i = 0; i < n; ++i) {
            if (triangle_albedo[triangle[i]] != kTexturedAlbedo) {
                EXPECT_EQ(scalar[i], triangle_albedo[triangle[i]]) << i;
                continue;
            }
            // The texture varies by at most its contrast around its albedo, clamped to [0, 1].
            EXPECT_GE(scalar[i], std::max(0.0f, texture.albedo * (1 - texture.contrast) - 1e-6f)) << i;
            EXPECT_LE(scalar[i], std::min(1.0f, texture.albedo * (1 + texture.contrast) + 1e-6f)) << i;
            clamped += scalar[i] == 0.0f || scalar[i] == 1.0f;
        }
        if (t == 0) {
            // The identity frame: the texture at the camera point's own x, y.
            EXPECT_EQ(scalar[1], texture.at(x[1], y[1]));
            EXPECT_GT(clamped, 0u) << "the clamp was not reached";
        }
    }
}

TEST(ShadeRows, PatternRowMatchesThePatternBitForBit) {
    REQUIRE_VECTOR_ROWS();
    const Projector projector(0x5eed, 0.5, 2.5, Vec3d(0.03, 0, 0), 540.0, 640, 480, 1.0);
    Rng rng(12);
    const size_t n = 4003;
    std::vector<float> x(n), y(n), z(n);
    for (size_t i = 0; i < n; ++i) {
        z[i] = float(rng.uniform(-0.2, 2.0));  // some behind the projector
        x[i] = float(rng.uniform(-1.0, 1.0)) * std::abs(z[i]);  // some outside its field
        y[i] = float(rng.uniform(-0.8, 0.8)) * std::abs(z[i]);
    }
    // The edges of the tests: on the projector's plane, exactly at its centre, NaN.
    z[7] = projector.position().z() + Projector::kNearZ;
    x[8] = projector.position().x();
    y[8] = projector.position().y();
    z[9] = std::numeric_limits<float>::quiet_NaN();
    x[10] = std::numeric_limits<float>::infinity();
    std::vector<float> scalar(n), vector(n);
    pattern_row(projector, x.data(), y.data(), z.data(), n, scalar.data(), ShadeIsa::kScalar);
    for (ShadeIsa isa : vector_isas()) {
        pattern_row(projector, x.data(), y.data(), z.data(), n, vector.data(), isa);
        EXPECT_TRUE(bits_equal(scalar, vector)) << name(isa);
    }
    size_t lit = 0, dark = 0, between = 0;
    for (float p : scalar) (p == 0 ? dark : p == 1 ? lit : between)++;
    EXPECT_GT(lit, 0u);
    EXPECT_GT(dark, n / 10) << "outside and behind must be reached";
    EXPECT_GT(between, n / 10) << "the bilinear blend must be reached";
}

TEST(ShadeRows, DiffuseRadianceRowMatchesTheScalarShadingBitForBit) {
    REQUIRE_VECTOR_ROWS();
    const Projector projector(0x5eed, 0.5, 2.5, Vec3d(0.03, 0, 0), 540.0, 640, 480, 1.3);
    RenderSettings settings;
    settings.second_light_position = Vec3d(0.4, -0.3, -0.6);
    settings.second_light_power = 0.7;
    Rng rng(14);
    const size_t n = 3005;
    std::vector<float> x(n), y(n), z(n), nx(n), ny(n), nz(n), pattern(n), cosine(n), albedo(n);
    for (size_t i = 0; i < n; ++i) {
        z[i] = float(rng.uniform(0.2, 1.5));
        x[i] = float(rng.uniform(-0.5, 0.5)) * z[i];
        y[i] = float(rng.uniform(-0.4, 0.4)) * z[i];
        const Vec3d normal = Vec3d(rng.normal(), rng.normal(), -std::abs(rng.normal()) - 0.1).normalized();
        nx[i] = float(normal.x());
        ny[i] = float(normal.y());
        nz[i] = float(normal.z());
        pattern[i] = i % 4 == 0 ? 0.0f : float(rng.uniform(0.0, 1.0));  // 0: dark or in shadow
        cosine[i] = i % 3 == 0 ? 0.0f : float(rng.uniform(0.0, 1.0));   // 0: the room light does not reach
        albedo[i] = float(rng.uniform(0.0, 0.9));
    }
    const SurfaceRow row{x.data(), y.data(), z.data(), nx.data(), ny.data(), nz.data(),
                         pattern.data(), cosine.data(), albedo.data(), n};
    std::vector<float> scalar(n), vector(n);
    diffuse_radiance_row(row, projector, settings, scalar.data(), ShadeIsa::kScalar);
    SurfacePoint s;
    s.point = Vec3f(x[1], y[1], z[1]);
    s.normal = Vec3f(nx[1], ny[1], nz[1]);
    s.pattern = pattern[1];
    s.second_cosine = cosine[1];
    EXPECT_EQ(scalar[1], diffuse_radiance(s, albedo[1], projector, settings));
    EXPECT_GT(scalar[1], float(settings.ambient) * albedo[1]) << "point 1 must be lit";
    for (ShadeIsa isa : vector_isas()) {
        diffuse_radiance_row(row, projector, settings, vector.data(), isa);
        EXPECT_TRUE(bits_equal(scalar, vector)) << name(isa);
    }
}

TEST(ShadeRows, ClearTexelsRowMatchesTheScalarTestBitForBit) {
    REQUIRE_VECTOR_ROWS();
    RasterView view;  // a light's map, offset and smaller than the points' spread
    view.origin = Vec3d(0.1, -0.05, -0.3);
    view.fx = view.fy = 150.0;
    view.cx = 60.5;
    view.cy = 40.5;
    view.width = 121;
    view.height = 81;
    Rng rng(15);
    // Patches of a few triangle ids and holes, so that all four texels agree often.
    std::vector<uint32_t> map(size_t(view.width) * size_t(view.height));
    for (size_t i = 0; i < map.size(); ++i) {
        const size_t patch = (i % size_t(view.width)) / 9 + 20 * ((i / size_t(view.width)) / 7);
        map[i] = patch % 5 == 0 ? kNoTriangle : uint32_t(patch % 4);
    }
    const size_t n = 2003;
    std::vector<Vec3d> points(n);
    std::vector<uint32_t> own(n);
    for (size_t i = 0; i < n; ++i) {
        const double z = rng.uniform(-0.5, 1.5);  // some behind the map's origin
        points[i] = Vec3d(rng.uniform(-0.6, 0.7) * std::abs(z), rng.uniform(-0.5, 0.4) * std::abs(z), z);
        own[i] = uint32_t(rng.uniform_int(0, 3));
    }
    points[3] = Vec3d(std::numeric_limits<double>::quiet_NaN(), 0, 1);
    // The second half: rows of an image, neighbours about a texel apart (the kernel's
    // window case), one of them on the map's last two rows (where the window would run
    // past the map's end).
    for (size_t i = n / 2; i < n; ++i) {
        const size_t k = i - n / 2, per_row = 140;
        const double v = k / per_row == 0 ? 79.5 : 5.0 + 17.3 * double(k / per_row);  // map rows
        const double z = 1.0 + 0.02 * double(k / per_row);
        const double u = -5.0 + 0.93 * double(k % per_row);  // map columns, from before its left edge
        const double qz = z - view.origin.z();
        points[i] = Vec3d(view.origin.x() + (u - view.cx) * qz / view.fx, view.origin.y() + (v - view.cy) * qz / view.fy, z);
    }
    std::vector<double> x(n), y(n), z(n);
    for (size_t i = 0; i < n; ++i) {
        x[i] = points[i].x();
        y[i] = points[i].y();
        z[i] = points[i].z();
    }
    std::vector<uint8_t> scalar(n), vector(n);
    clear_texels_row(view, map.data(), x.data(), y.data(), z.data(), own.data(), n, scalar.data(), ShadeIsa::kScalar);
    for (ShadeIsa isa : vector_isas()) {
        clear_texels_row(view, map.data(), x.data(), y.data(), z.data(), own.data(), n, vector.data(), isa);
        EXPECT_EQ(scalar, vector) << name(isa);
    }
    size_t clear = 0, inside = 0;
    for (size_t i = 0; i < n; ++i) {
        size_t x0, y0;
        if (!texel_of(view, points[i], x0, y0)) {
            EXPECT_EQ(scalar[i], 0) << i;
            continue;
        }
        ++inside;
        const uint32_t t = map[y0 * size_t(view.width) + x0];
        if (t != own[i] && t != kNoTriangle) {
            EXPECT_EQ(scalar[i], 0) << i;
        }
        clear += scalar[i];
    }
    EXPECT_GT(clear, n / 20) << "the clear case must be reached";
    EXPECT_GT(inside - clear, n / 20) << "texels of other triangles must be reached";
    EXPECT_LT(inside, n - n / 20) << "points outside the map must be reached";
}

TEST(ShadeRows, RayHitsRowMatchesTheScalarIntersectionBitForBit) {
    REQUIRE_VECTOR_ROWS();
    Rng rng(16);
    // Triangles' planes at random orientations (both sides towards the camera), a row of
    // columns with their rays, and the hits of a few of them.
    const size_t triangles = 500, width = 640, n = 1003;  // a tail after the 4-wide steps
    std::vector<Vec3d> normals(triangles);
    std::vector<double> numerators(triangles), offsets(triangles);
    const Vec3d origin(0.05, 0, 0);
    for (size_t t = 0; t < triangles; ++t) {
        normals[t] = Vec3d(rng.normal(), rng.normal(), rng.normal()).normalized();
        if (t == 7) normals[t] = Vec3d(1, 0, 0);  // a plane the rays of column 0 run along: n.d = 0
        offsets[t] = normals[t].dot(Vec3d(rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), rng.uniform(0.4, 1.2)));
        numerators[t] = offsets[t] - normals[t].dot(origin);
    }
    std::vector<double> ray_x(width);
    for (size_t x = 0; x < width; ++x) ray_x[x] = (double(x) - 319.5) / 540.0;
    ray_x[0] = 0.0;
    // Runs of neighbouring columns on one triangle, as in an image (the kernel's fast case),
    // between scattered columns and triangles.
    std::vector<int> column(n);
    std::vector<uint32_t> triangle(n);
    for (size_t i = 0; i < n;) {
        const size_t run = std::min(n - i, size_t(rng.uniform_int(1, 12)));
        const bool same = rng.uniform(0.0, 1.0) < 0.5;
        const int start = int(rng.uniform_int(0, int64_t(width) - 12));
        const uint32_t t = uint32_t(rng.uniform_int(0, int64_t(triangles) - 1));
        for (size_t k = 0; k < run; ++k, ++i) {
            column[i] = same ? start + int(k) : int(rng.uniform_int(0, int64_t(width) - 1));
            triangle[i] = same ? t : uint32_t(rng.uniform_int(0, int64_t(triangles) - 1));
        }
    }
    column[5] = 0;
    triangle[5] = 7;
    const RowRays rays{origin, ray_x.data(), -0.21, normals.data(), numerators.data(), Vec3d(0.03, -0.01, 0.0)};
    struct Points {
        explicit Points(size_t n) : d(6, std::vector<double>(n)), f(7, std::vector<float>(n)), faces(n) {}
        std::vector<std::vector<double>> d;
        std::vector<std::vector<float>> f;
        std::vector<uint8_t> faces;
        RowPoints view() {
            return {d[0].data(), d[1].data(), d[2].data(), d[3].data(), d[4].data(), d[5].data(), f[0].data(),
                    f[1].data(), f[2].data(), f[3].data(), f[4].data(), f[5].data(), f[6].data(), faces.data()};
        }
    } scalar(n), vector(n);
    ray_hits_row(rays, column.data(), triangle.data(), n, scalar.view(), ShadeIsa::kScalar);
    for (ShadeIsa isa : vector_isas()) {
        ray_hits_row(rays, column.data(), triangle.data(), n, vector.view(), isa);
        for (int k = 0; k < 6; ++k)
            EXPECT_EQ(std::memcmp(scalar.d[size_t(k)].data(), vector.d[size_t(k)].data(), n * sizeof(double)), 0)
                << k << ", " << name(isa);
        for (int k = 0; k < 7; ++k) EXPECT_TRUE(bits_equal(scalar.f[size_t(k)], vector.f[size_t(k)])) << k << ", " << name(isa);
        EXPECT_EQ(scalar.faces, vector.faces) << name(isa);
    }
    // What the scalar row computes: the point on the ray and on the plane, the normal facing
    // the camera, the depth.
    size_t flipped = 0, facing_light = 0;
    for (size_t i = 0; i < n; ++i) {
        if (i == 5) continue;
        const Vec3d p(scalar.d[0][i], scalar.d[1][i], scalar.d[2][i]), normal(scalar.d[3][i], scalar.d[4][i], scalar.d[5][i]);
        const Vec3d d(ray_x[size_t(column[i])], -0.21, 1.0);
        if (!(std::abs(p.z() - origin.z()) < 1e3)) continue;  // a plane nearly along the ray
        EXPECT_NEAR(normals[triangle[i]].dot(p), offsets[triangle[i]], 1e-9 * std::max(1.0, p.norm())) << i;
        EXPECT_LT((p - origin - (p.z() - origin.z()) * d).norm(), 1e-9 * std::max(1.0, p.norm())) << i;
        EXPECT_LE(normal.dot(d), 0.0) << i;
        EXPECT_NEAR(std::abs(normal.dot(normals[triangle[i]])), 1.0, 1e-12) << i;
        EXPECT_EQ(scalar.f[6][i], float(p.z() - origin.z())) << i;
        flipped += normal.dot(normals[triangle[i]]) < 0;
        facing_light += scalar.faces[i];
        EXPECT_EQ(scalar.faces[i], normal.dot(rays.light - p) > 0) << i;
    }
    EXPECT_GT(flipped, n / 5) << "both sides of the planes must face the camera";
    EXPECT_LT(flipped, n - n / 5);
    EXPECT_GT(facing_light, n / 20);
    EXPECT_LT(facing_light, n - n / 20);
    EXPECT_FALSE(std::isfinite(scalar.d[2][5])) << "a ray along its plane meets it nowhere";
}

TEST(ShadeRows, SpecularRowMatchesTheHighlightBitForBit) {
    REQUIRE_VECTOR_ROWS();
    const Projector projector(0x5eed, 0.5, 2.5, Vec3d(0.03, 0, 0), 540.0, 640, 480, 1.3);
    Rng rng(17);
    const size_t n = 2005;  // a tail after the 8-wide steps
    std::vector<float> x(n), y(n), z(n), nx(n), ny(n), nz(n), pattern(n), specular(n), exponent(n);
    std::vector<double> ray_x(n);
    const double ray_y = -0.13;
    for (size_t i = 0; i < n; ++i) {
        ray_x[i] = rng.uniform(-0.6, 0.6);
        const double depth = rng.uniform(0.3, 1.5);
        x[i] = float(ray_x[i] * depth);
        y[i] = float(ray_y * depth);
        z[i] = float(depth);
        // Normals towards the camera, tilted so that the highlight is sometimes near its
        // peak and sometimes zero (the half vector behind the surface).
        const Vec3d normal = Vec3d(rng.normal(), rng.normal(), -std::abs(rng.normal()) - 0.3).normalized();
        nx[i] = float(normal.x());
        ny[i] = float(normal.y());
        nz[i] = float(normal.z());
        pattern[i] = i % 5 == 0 ? 0.0f : float(rng.uniform(0.0, 1.0));       // 0: no dot, no highlight
        specular[i] = i % 7 == 0 ? 0.0005f : float(rng.uniform(0.0, 1.5));   // 0.0005: matte
        exponent[i] = float(rng.uniform(4.0, 400.0));
    }
    const HighlightRow row{x.data(), y.data(), z.data(), nx.data(), ny.data(), nz.data(), ray_x.data(), ray_y,
                           pattern.data(), specular.data(), exponent.data(), n};
    std::vector<float> scalar(n), vector(n);
    specular_row(row, projector, scalar.data(), ShadeIsa::kScalar);
    for (ShadeIsa isa : vector_isas()) {
        specular_row(row, projector, vector.data(), isa);
        EXPECT_TRUE(bits_equal(scalar, vector)) << name(isa);
    }
    size_t zero = 0, bright = 0;
    for (size_t i = 0; i < n; ++i) {
        zero += scalar[i] == 0.0f;
        bright += scalar[i] > 0.01f;
        if (!(pattern[i] > 0) || !(specular[i] > kMinSpecular)) {
            EXPECT_EQ(scalar[i], 0.0f) << i;
        }
    }
    EXPECT_GT(bright, n / 50) << "highlights near their peak must be reached";
    EXPECT_GT(zero, n / 5);
    // The scalar row is the renderer's highlight with the view along the camera ray.
    const size_t i = 1;
    SurfacePoint s;
    s.point = Vec3f(x[i], y[i], z[i]);
    s.normal = Vec3f(nx[i], ny[i], nz[i]);
    s.view = (-Vec3d(ray_x[i], ray_y, 1.0).normalized()).cast<float>();
    s.pattern = pattern[i];
    Material m;
    m.specular = specular[i];
    m.specular_exponent = exponent[i];
    EXPECT_EQ(scalar[i], specular_highlight(s, m, projector));
}

namespace {

// Radiances a sensor row is tested on: below 0 and above white, with +0 and -0.
std::vector<float> sensor_radiances(Rng& rng, size_t n) {
    std::vector<float> radiance(n);
    for (size_t i = 0; i < n; ++i) radiance[i] = float(rng.uniform(-0.1, 1.6));
    radiance[3] = 0.0f;
    radiance[4] = -0.0f;
    return radiance;
}

}  // namespace

TEST(ShadeRows, ColourResponseRowMatchesTheColourResponseBitForBit) {
    REQUIRE_VECTOR_ROWS();
    Rng rng(17);
    const size_t n = 3 * 683 + 2;  // a band of RGB values with a ragged end
    const std::vector<float> radiance = sensor_radiances(rng, n);
    for (int variant = 0; variant < 3; ++variant) {
        RenderSettings settings;
        settings.shot_noise = variant == 1 ? 0.0 : 0.3;
        settings.read_noise = variant == 2 ? 0.0 : 1.5;
        settings.gain = 3.0;  // not the colour camera's: it must not apply
        settings.noise_seed = rng.next_u64();
        const double exposure = 0.7 + 0.4 * variant;
        const uint64_t first = variant == 0 ? 0 : variant == 1 ? 999 : (uint64_t(1) << 63) - 5;
        std::vector<uint8_t> scalar(n), vector(n);
        colour_response_row(radiance.data(), first, n, exposure, settings, scalar.data(), ShadeIsa::kScalar);
        EXPECT_EQ(scalar[100], colour_response(radiance[100], first + 100, exposure, settings));
        for (ShadeIsa isa : vector_isas()) {
            colour_response_row(radiance.data(), first, n, exposure, settings, vector.data(), isa);
            EXPECT_EQ(scalar, vector) << "variant " << variant << ", " << name(isa);
        }
        EXPECT_NE(std::count(scalar.begin(), scalar.end(), 0), 0);
        EXPECT_NE(std::count(scalar.begin(), scalar.end(), 255), 0);
    }
}

TEST(ShadeRows, SensorRowMatchesTheSensorResponseBitForBit) {
    REQUIRE_VECTOR_ROWS();
    Rng rng(13);
    const size_t n = 2051;
    const std::vector<float> radiance = sensor_radiances(rng, n);
    for (int variant = 0; variant < 4; ++variant) {
        RenderSettings settings;
        settings.exposure = 0.8 + 0.3 * variant;
        settings.gain = variant == 2 ? 2.0 : 1.0;
        settings.shot_noise = variant == 1 ? 0.0 : 0.3;
        settings.read_noise = variant == 3 ? 0.0 : 1.5;
        settings.noise_seed = rng.next_u64();
        // A first index near the top of the range: the hashes' 64-bit index arithmetic wraps.
        const uint64_t first = variant == 0 ? 0 : variant == 1 ? 12345 : (uint64_t(1) << 63) - 7;
        std::vector<uint8_t> scalar(n), vector(n);
        sensor_response_row(radiance.data(), first, n, settings, scalar.data(), ShadeIsa::kScalar);
        EXPECT_EQ(scalar[100], sensor_response(radiance[100], first + 100, settings));
        for (ShadeIsa isa : vector_isas()) {
            sensor_response_row(radiance.data(), first, n, settings, vector.data(), isa);
            EXPECT_EQ(scalar, vector) << "variant " << variant << ", " << name(isa);
        }
        size_t black = 0, white = 0;
        for (uint8_t v : scalar) {
            black += v == 0;
            white += v == 255;
        }
        EXPECT_GT(black, 0u);
        EXPECT_GT(white, 0u);
    }
}

TEST(ShadeRows, RendersAreIdenticalWithScalarAndVectorRows) {
    REQUIRE_VECTOR_ROWS();
    EmbreeDevice device(2);
    for (uint64_t seed = 0; seed < 4; ++seed) {
        sgg_config c = medium_mode_config();
        c.use_bin = seed % 2;
        c.max_objects = 3;
        c.second_light = seed < 2;
        const auto family = dropped_family_view(c, device, 3000 + seed, 4000 + seed);
        const ViewScene& view = family->view;
        RenderSettings settings = render_settings_of(c);
        settings.noise_seed = 77 + seed;
        settings.supersampling = seed == 3 ? 2 : 1;
        const Projector projector = projector_of(c);
        StereoImages scalar, vector;
        settings.shade_isa = ShadeIsa::kScalar;
        render_stereo(view.rtc, view.materials, projector, settings, scalar);
        for (ShadeIsa isa : vector_isas()) {
            settings.shade_isa = isa;
            render_stereo(view.rtc, view.materials, projector, settings, vector);
            EXPECT_EQ(scalar.left, vector.left) << "seed " << seed << ", " << name(isa);
            EXPECT_EQ(scalar.right, vector.right) << "seed " << seed << ", " << name(isa);
            EXPECT_TRUE(bits_equal(scalar.depth_gt, vector.depth_gt)) << "seed " << seed << ", " << name(isa);
            EXPECT_EQ(scalar.mask, vector.mask) << "seed " << seed << ", " << name(isa);
        }
    }
}

// The rows against values worked out from the shading model's definitions, not from the
// functions the rows vectorise: a change to the model's arithmetic fails here even where the
// scalar and vector rows still agree with each other.

TEST(ShadeRows, TheSensorReadsExposureTimesRadianceAndItsNoiseHasTheModelsSpread) {
    RenderSettings settings;
    settings.exposure = 0.8;
    settings.gain = 1.0;
    settings.shot_noise = 0.0;
    settings.read_noise = 0.0;
    // Without noise: round(0.8 * 255 * r), clamped to [0, 255].
    const std::vector<float> radiance = {0.5f, 0.25f, 2.0f, -0.1f, 0.0f, 1.0f / 204.0f * 10.6f};
    const std::vector<uint8_t> expected = {102, 51, 255, 0, 0, 11};
    std::vector<uint8_t> out(radiance.size());
    sensor_response_row(radiance.data(), 0, radiance.size(), settings, out.data(), ShadeIsa::kScalar);
    EXPECT_EQ(out, expected);
    // With shot and read noise at a constant 0.5: mean 102, standard deviation
    // sqrt(0.3^2 * 102 + 1.5^2) = 3.38 DN, and neighbouring pixels uncorrelated.
    settings.shot_noise = 0.3;
    settings.read_noise = 1.5;
    settings.noise_seed = 99;
    const size_t n = 40000;
    const std::vector<float> flat(n, 0.5f);
    std::vector<uint8_t> noisy(n);
    sensor_response_row(flat.data(), 7, n, settings, noisy.data(), ShadeIsa::kScalar);
    double sum = 0, sum2 = 0, lag = 0;
    for (size_t i = 0; i < n; ++i) {
        sum += noisy[i];
        sum2 += double(noisy[i]) * noisy[i];
        if (i > 0) lag += (double(noisy[i]) - 102.0) * (double(noisy[i - 1]) - 102.0);
    }
    const double mean = sum / double(n), variance = sum2 / double(n) - mean * mean;
    EXPECT_NEAR(mean, 102.0, 0.1);
    EXPECT_NEAR(std::sqrt(variance), std::sqrt(0.09 * 102.0 + 2.25), 0.1);
    EXPECT_LT(std::abs(lag / double(n - 1)) / variance, 0.03);
}

TEST(ShadeRows, ADotFacingTheProjectorAtTheReferenceDistanceGetsItsPower) {
    // The projector 3 cm right of the camera; the point 0.5 m (kReferenceDistanceM) in front
    // of it, facing it: albedo (ambient + power). The room light at distance d with cosine c
    // adds albedo power2 c (0.5 / d)^2.
    const double power = 1.3;
    const Projector projector(0x5eed, 0.5, 2.5, Vec3d(0.03, 0, 0), 540.0, 640, 480, power);
    RenderSettings settings;
    settings.ambient = 0.08;
    settings.second_light_power = 0.7;
    settings.second_light_position = Vec3d(0.03, 0, -0.5);  // 1 m behind the point
    const float x[2] = {0.03f, 0.03f}, y[2] = {0, 0}, z[2] = {0.5f, 0.5f};
    const float nx[2] = {0, 0}, ny[2] = {0, 0}, nz[2] = {-1, -1};
    const float pattern[2] = {1.0f, 0.0f}, cosine[2] = {0.0f, 0.6f}, albedo[2] = {0.5f, 0.4f};
    const SurfaceRow row{x, y, z, nx, ny, nz, pattern, cosine, albedo, 2};
    float out[2];
    diffuse_radiance_row(row, projector, settings, out, ShadeIsa::kScalar);
    EXPECT_NEAR(out[0], 0.5 * (0.08 + power), 1e-6);
    EXPECT_NEAR(out[1], 0.4 * (0.08 + 0.7 * 0.6 * 0.25), 1e-6);
}

TEST(ShadeRows, TheHighlightPeaksAtTheMirrorDirection) {
    // A normal halfway between the directions to the projector and to the camera: the
    // highlight is specular x irradiance (power at 0.5 m), whatever the exponent; turned
    // away from that, it falls.
    const double power = 1.3;
    const Projector projector(0x5eed, 0.5, 2.5, Vec3d(0.03, 0, 0), 540.0, 640, 480, power);
    const Vec3d p(0.03, 0, 0.5), to_light = Vec3d(0, 0, -1), to_camera = -p.normalized();
    const Vec3d mirror = (to_light + to_camera).normalized(), tilted = (mirror + Vec3d(0.2, 0.1, 0)).normalized();
    const float x[2] = {float(p.x()), float(p.x())}, y[2] = {0, 0}, z[2] = {float(p.z()), float(p.z())};
    const float nx[2] = {float(mirror.x()), float(tilted.x())}, ny[2] = {float(mirror.y()), float(tilted.y())},
                nz[2] = {float(mirror.z()), float(tilted.z())};
    const double ray_x[2] = {p.x() / p.z(), p.x() / p.z()};
    const float pattern[2] = {1, 1}, specular[2] = {0.6f, 0.6f}, exponent[2] = {80, 80};
    const HighlightRow row{x, y, z, nx, ny, nz, ray_x, 0.0, pattern, specular, exponent, 2};
    float out[2];
    specular_row(row, projector, out, ShadeIsa::kScalar);
    EXPECT_NEAR(out[0], 0.6 * power, 1e-4);
    EXPECT_LT(out[1], 0.5f * out[0]);
}

TEST(ShadeRows, TheProjectedPatternLightsItsFillFraction) {
    // Points spread over the projector's field at 0.8 m: the pattern's mean is its fill.
    for (double fill : {0.3, 0.5}) {
        const Projector projector(0x5eed, fill, 2.5, Vec3d(0.03, 0, 0), 540.0, 640, 480, 1.0);
        Rng rng(21);
        const size_t n = 20000;
        std::vector<float> x(n), y(n), z(n, 0.8f), out(n);
        for (size_t i = 0; i < n; ++i) {
            x[i] = float(0.03 + rng.uniform(-0.3, 0.3));
            y[i] = float(rng.uniform(-0.2, 0.2));
        }
        pattern_row(projector, x.data(), y.data(), z.data(), n, out.data(), ShadeIsa::kScalar);
        double mean = 0;
        for (float v : out) mean += v;
        EXPECT_NEAR(mean / double(n), fill, 0.04) << fill;
    }
}
