#include "render/shade_rows.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/rng.hpp"

namespace sgg::detail {

namespace {

void ray_hits_scalar(const RowRays& rays, const int* column, const uint32_t* triangle, size_t begin, size_t n,
                     const RowPoints& out) {
    for (size_t i = begin; i < n; ++i) {
        const Vec3d d(rays.ray_x[column[i]], rays.ray_y, 1.0);
        const Vec3d& unit_normal = rays.unit_normals[triangle[i]];
        const double facing = unit_normal.dot(d);  // its sign tells which side the camera sees
        const double z = rays.plane_numerators[triangle[i]] / facing;
        const Vec3d normal = facing > 0 ? Vec3d(-unit_normal) : unit_normal;
        const Vec3d point = rays.origin + z * d;
        out.x[i] = point.x();
        out.y[i] = point.y();
        out.z[i] = point.z();
        out.nx[i] = normal.x();
        out.ny[i] = normal.y();
        out.nz[i] = normal.z();
        out.xf[i] = float(point.x());
        out.yf[i] = float(point.y());
        out.zf[i] = float(point.z());
        out.nxf[i] = float(normal.x());
        out.nyf[i] = float(normal.y());
        out.nzf[i] = float(normal.z());
        out.depth[i] = float(z);
        out.faces_light[i] = normal.dot(rays.light - point) > 0;
    }
}

void albedo_scalar(const AlbedoRow& row, size_t begin, float* out) {
    for (size_t i = begin; i < row.n; ++i) {
        const float albedo = row.triangle_albedo[row.triangle[i]];
        if (albedo != kTexturedAlbedo) {
            out[i] = albedo;
            continue;
        }
        const Vec3f w = row.world_from_camera * Vec3f(row.x[i], row.y[i], row.z[i]);
        out[i] = row.texture->at(w.x(), w.y());
    }
}

void pattern_scalar(const Projector& projector, const float* x, const float* y, const float* z, size_t n,
                    float* out) {
    for (size_t i = 0; i < n; ++i) out[i] = projector.pattern_at(Vec3f(x[i], y[i], z[i]));
}

void diffuse_radiance_scalar(const SurfaceRow& row, size_t begin, const Projector& projector,
                             const RenderSettings& settings, float* out) {
    for (size_t i = begin; i < row.n; ++i) {
        SurfacePoint s;
        s.point = Vec3f(row.x[i], row.y[i], row.z[i]);
        s.normal = Vec3f(row.nx[i], row.ny[i], row.nz[i]);
        s.pattern = row.pattern[i];
        s.second_cosine = row.second_cosine[i];
        out[i] = diffuse_radiance(s, row.albedo[i], projector, settings);
    }
}

void specular_scalar(const HighlightRow& row, size_t begin, const Projector& projector, float* out) {
    for (size_t i = begin; i < row.n; ++i) {
        SurfacePoint s;
        s.point = Vec3f(row.x[i], row.y[i], row.z[i]);
        s.normal = Vec3f(row.nx[i], row.ny[i], row.nz[i]);
        s.view = (-Vec3d(row.ray_x[i], row.ray_y, 1.0).normalized()).cast<float>();
        s.pattern = row.pattern[i];
        Material m;
        m.specular = row.specular[i];
        m.specular_exponent = row.exponent[i];
        out[i] = specular_highlight(s, m, projector);
    }
}

void clear_texels_scalar(const RasterView& view, const uint32_t* map, const double* x, const double* y,
                         const double* z, const uint32_t* own, size_t begin, size_t n, uint8_t* clear) {
    const size_t w = size_t(view.width);
    for (size_t i = begin; i < n; ++i) {
        size_t x0, y0;
        clear[i] = 0;
        if (!texel_of(view, Vec3d(x[i], y[i], z[i]), x0, y0)) continue;
        const size_t at = y0 * w + x0;
        bool all = true;
        for (size_t texel : {at, at + 1, at + w, at + w + 1}) all = all && (map[texel] == own[i] || map[texel] == kNoTriangle);
        clear[i] = all;
    }
}

void sensor_response_scalar(const float* radiance, uint64_t first_index, size_t n, const RenderSettings& settings,
                            uint8_t* out) {
    for (size_t i = 0; i < n; ++i) out[i] = sensor_response(radiance[i], first_index + i, settings);
}

void colour_response_scalar(const float* radiance, uint64_t first_index, size_t n, double exposure,
                            const RenderSettings& settings, uint8_t* out) {
    for (size_t i = 0; i < n; ++i) out[i] = colour_response(radiance[i], first_index + i, exposure, settings);
}

}  // namespace

// The AVX2 rows. Each step mirrors one operation of the scalar function it replaces, in its
// order; where the scalar code branches (a bounds test, std::clamp) the vector code computes
// both sides and selects with the same comparison.
#pragma GCC push_options
#pragma GCC target("avx2")
namespace avx2 {
namespace {

// (v < lo) ? lo : (hi < v) ? hi : v, as std::clamp.
inline __m256 clamp(__m256 v, __m256 lo, __m256 hi) {
    const __m256 upper = _mm256_blendv_ps(v, hi, _mm256_cmp_ps(hi, v, _CMP_LT_OQ));
    return _mm256_blendv_ps(upper, lo, _mm256_cmp_ps(v, lo, _CMP_LT_OQ));
}

// (x0 * y0 + x1 * y1) + x2 * y2: the order in which Eigen sums the dot product of double
// 3-vectors (unlike float ones, see the float dot3 below).
inline __m256d dot3(__m256d x0, __m256d x1, __m256d x2, __m256d y0, __m256d y1, __m256d y2) {
    return _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(x0, y0), _mm256_mul_pd(x1, y1)), _mm256_mul_pd(x2, y2));
}

void ray_hits(const RowRays& rays, const int* column, const uint32_t* triangle, size_t n, const RowPoints& points) {
    const RowPoints out = points;  // a local copy: the byte stores below could alias the caller's pointers
    static_assert(sizeof(Vec3d) == 3 * sizeof(double), "normals are read as packed x, y, z triples");
    const double* normals = rays.unit_normals->data();
    const __m256d ox = _mm256_set1_pd(rays.origin.x()), oy = _mm256_set1_pd(rays.origin.y()),
                  oz = _mm256_set1_pd(rays.origin.z());
    const __m256d lx = _mm256_set1_pd(rays.light.x()), ly = _mm256_set1_pd(rays.light.y()),
                  lz = _mm256_set1_pd(rays.light.z());
    const __m256d ry = _mm256_set1_pd(rays.ray_y), zero = _mm256_setzero_pd(), sign = _mm256_set1_pd(-0.0);
    const __m256d every_lane = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        // Neighbouring hits mostly share a triangle and are neighbouring columns: then
        // broadcasts and a plain load replace the gathers.
        const __m128i t = _mm_loadu_si128(reinterpret_cast<const __m128i*>(triangle + i));
        __m256d ux, uy, uz, numerator;
        if (_mm_movemask_epi8(_mm_cmpeq_epi32(t, _mm_shuffle_epi32(t, 0))) == 0xFFFF) {
            const Vec3d& u = rays.unit_normals[triangle[i]];
            ux = _mm256_set1_pd(u.x());
            uy = _mm256_set1_pd(u.y());
            uz = _mm256_set1_pd(u.z());
            numerator = _mm256_set1_pd(rays.plane_numerators[triangle[i]]);
        } else {
            const __m128i at = _mm_add_epi32(t, _mm_add_epi32(t, t));  // 3 t
            // (Masked gathers with a zero source: GCC 12 warns about the plain one's undefined source.)
            ux = _mm256_mask_i32gather_pd(zero, normals, at, every_lane, 8);
            uy = _mm256_mask_i32gather_pd(zero, normals + 1, at, every_lane, 8);
            uz = _mm256_mask_i32gather_pd(zero, normals + 2, at, every_lane, 8);
            numerator = _mm256_mask_i32gather_pd(zero, rays.plane_numerators, t, every_lane, 8);
        }
        const __m128i columns = _mm_loadu_si128(reinterpret_cast<const __m128i*>(column + i));
        const __m128i run = _mm_add_epi32(_mm_set1_epi32(column[i]), _mm_setr_epi32(0, 1, 2, 3));
        const __m256d rx = _mm_movemask_epi8(_mm_cmpeq_epi32(columns, run)) == 0xFFFF
                               ? _mm256_loadu_pd(rays.ray_x + column[i])
                               : _mm256_mask_i32gather_pd(zero, rays.ray_x, columns, every_lane, 8);
        // d = (rx, ry, 1): the products with its 1 are exact, so they are left out.
        const __m256d facing = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(ux, rx), _mm256_mul_pd(uy, ry)), uz);
        const __m256d z = _mm256_div_pd(numerator, facing);
        const __m256d flip = _mm256_and_pd(_mm256_cmp_pd(facing, zero, _CMP_GT_OQ), sign);
        const __m256d nx = _mm256_xor_pd(ux, flip), ny = _mm256_xor_pd(uy, flip), nz = _mm256_xor_pd(uz, flip);
        const __m256d px = _mm256_add_pd(ox, _mm256_mul_pd(z, rx)), py = _mm256_add_pd(oy, _mm256_mul_pd(z, ry)),
                      pz = _mm256_add_pd(oz, z);
        _mm256_storeu_pd(out.x + i, px);
        _mm256_storeu_pd(out.y + i, py);
        _mm256_storeu_pd(out.z + i, pz);
        _mm256_storeu_pd(out.nx + i, nx);
        _mm256_storeu_pd(out.ny + i, ny);
        _mm256_storeu_pd(out.nz + i, nz);
        _mm_storeu_ps(out.xf + i, _mm256_cvtpd_ps(px));
        _mm_storeu_ps(out.yf + i, _mm256_cvtpd_ps(py));
        _mm_storeu_ps(out.zf + i, _mm256_cvtpd_ps(pz));
        _mm_storeu_ps(out.nxf + i, _mm256_cvtpd_ps(nx));
        _mm_storeu_ps(out.nyf + i, _mm256_cvtpd_ps(ny));
        _mm_storeu_ps(out.nzf + i, _mm256_cvtpd_ps(nz));
        _mm_storeu_ps(out.depth + i, _mm256_cvtpd_ps(z));
        const __m256d to_light = dot3(nx, ny, nz, _mm256_sub_pd(lx, px), _mm256_sub_pd(ly, py), _mm256_sub_pd(lz, pz));
        // The four flags as bytes 0/1, stored at once.
        const uint32_t faces = uint32_t(_mm256_movemask_pd(_mm256_cmp_pd(to_light, zero, _CMP_GT_OQ)));
        const uint32_t bytes = (faces & 1u) | (faces & 2u) << 7 | (faces & 4u) << 14 | (faces & 8u) << 21;
        std::memcpy(out.faces_light + i, &bytes, 4);
    }
    ray_hits_scalar(rays, column, triangle, i, n, out);
}

// The low 64 bits of a * b in each lane, b given as its low and high 32-bit halves.
inline __m256i mul64(__m256i a, __m256i b_low, __m256i b_high) {
    const __m256i cross = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), b_low), _mm256_mul_epu32(a, b_high));
    return _mm256_add_epi64(_mm256_mul_epu32(a, b_low), _mm256_slli_epi64(cross, 32));
}

// mix64 (rng.hpp) in four lanes.
inline __m256i mix64(__m256i x) {
    constexpr uint64_t kC1 = kMix64Multiplier1, kC2 = kMix64Multiplier2;
    const __m256i c1_low = _mm256_set1_epi64x(int64_t(kC1 & 0xFFFFFFFFu)), c1_high = _mm256_set1_epi64x(int64_t(kC1 >> 32));
    const __m256i c2_low = _mm256_set1_epi64x(int64_t(kC2 & 0xFFFFFFFFu)), c2_high = _mm256_set1_epi64x(int64_t(kC2 >> 32));
    x = _mm256_add_epi64(x, _mm256_set1_epi64x(int64_t(kMix64Increment)));
    x = mul64(_mm256_xor_si256(x, _mm256_srli_epi64(x, 30)), c1_low, c1_high);
    x = mul64(_mm256_xor_si256(x, _mm256_srli_epi64(x, 27)), c2_low, c2_high);
    return _mm256_xor_si256(x, _mm256_srli_epi64(x, 31));
}

// The sums of the four 16-bit fields of mix64(seed ^ mix64(index)) for four indices, in the
// low 128 bits as four 32-bit integers (hash_normal's sum, exact in float).
inline __m128i hash_sums(__m256i seed, __m256i index) {
    const __m256i h = mix64(_mm256_xor_si256(seed, mix64(index)));
    const __m256i fields = _mm256_set1_epi64x(0x0000FFFF0000FFFFll);
    const __m256i pairs = _mm256_add_epi64(_mm256_and_si256(h, fields), _mm256_and_si256(_mm256_srli_epi64(h, 16), fields));
    const __m256i sums = _mm256_add_epi64(pairs, _mm256_srli_epi64(pairs, 32));
    return _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(sums, _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7)));
}

// hash_normal(seed, index + 2 k) for the eight lanes k (index: the first pixel's).
inline __m256 hash_normals(__m256i seed, uint64_t index) {
    const __m256i steps = _mm256_setr_epi64x(0, 2, 4, 6);
    const __m256i first = _mm256_add_epi64(_mm256_set1_epi64x(int64_t(index)), steps);
    const __m256i second = _mm256_add_epi64(first, _mm256_set1_epi64x(8));
    const __m256i sums = _mm256_set_m128i(hash_sums(seed, second), hash_sums(seed, first));
    return _mm256_mul_ps(_mm256_sub_ps(_mm256_cvtepi32_ps(sums), _mm256_set1_ps(kHashNormalMean)),
                         _mm256_set1_ps(kHashNormalScale));
}

// The lane traits of shade_kernels.hpp: eight floats.
struct Lanes {
    static constexpr size_t kLanes = 8;
    using F = __m256;
    using I = __m256i;
    using M = __m256;  // all ones or zero per lane
    static F set1(float v) { return _mm256_set1_ps(v); }
    static F load(const float* p) { return _mm256_loadu_ps(p); }
    static void store(float* p, F v) { _mm256_storeu_ps(p, v); }
    static F add(F a, F b) { return _mm256_add_ps(a, b); }
    static F sub(F a, F b) { return _mm256_sub_ps(a, b); }
    static F mul(F a, F b) { return _mm256_mul_ps(a, b); }
    static F div(F a, F b) { return _mm256_div_ps(a, b); }
    static F max(F a, F b) { return _mm256_max_ps(a, b); }
    static F sqrt(F a) { return _mm256_sqrt_ps(a); }
    static F floor(F a) { return _mm256_floor_ps(a); }
    static F clamp(F v, F lo, F hi) { return avx2::clamp(v, lo, hi); }
    static M lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
    static M gt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
    static M ge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
    static M eq(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_EQ_OQ); }
    static M both(M a, M b) { return _mm256_and_ps(a, b); }
    static bool any(M m) { return _mm256_movemask_ps(m) != 0; }
    static F keep(F v, M m) { return _mm256_and_ps(v, m); }               // v where m, else +0
    static F select(M m, F a, F b) { return _mm256_blendv_ps(a, b, m); }  // b where m, else a
    static I set1i(int v) { return _mm256_set1_epi32(v); }
    static I loadi(const uint32_t* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }
    static I truncate(F a) { return _mm256_cvttps_epi32(a); }
    static F to_float(I a) { return _mm256_cvtepi32_ps(a); }
    static I addi(I a, I b) { return _mm256_add_epi32(a, b); }
    static I subi(I a, I b) { return _mm256_sub_epi32(a, b); }
    static I andi(I a, I b) { return _mm256_and_si256(a, b); }
    static I mullo(I a, I b) { return _mm256_mullo_epi32(a, b); }
    template <int kBits> static I shl(I a) { return _mm256_slli_epi32(a, kBits); }
    template <int kBits> static I shr(I a) { return _mm256_srli_epi32(a, kBits); }
    static M eqi(I a, I b) { return _mm256_castsi256_ps(_mm256_cmpeq_epi32(a, b)); }
    static bool all_at_most(I a, int v) {
        return _mm256_testz_si256(_mm256_cmpgt_epi32(a, set1i(v)), _mm256_set1_epi32(-1));
    }
    static bool all_equal(I a, int v) { return _mm256_movemask_epi8(_mm256_cmpeq_epi32(a, set1i(v))) == -1; }
    static int hmin(I a) {
        a = _mm256_min_epi32(a, _mm256_shuffle_epi32(a, _MM_SHUFFLE(1, 0, 3, 2)));
        a = _mm256_min_epi32(a, _mm256_shuffle_epi32(a, _MM_SHUFFLE(2, 3, 0, 1)));
        return _mm256_cvtsi256_si32(_mm256_min_epi32(a, _mm256_permute2x128_si256(a, a, 1)));
    }
    static F gather(const float* base, I index) { return _mm256_i32gather_ps(base, index, 4); }
    // The 4 bytes at base + offset in each lane.
    static I gather_bytes4(const uint8_t* base, I offset) {
        return _mm256_i32gather_epi32(reinterpret_cast<const int*>(base), offset, 1);
    }
    static F permute(F table, I index) { return _mm256_permutevar8x32_ps(table, index); }  // table[index]
    static F hash_normals(uint64_t seed, uint64_t index) { return avx2::hash_normals(_mm256_set1_epi64x(int64_t(seed)), index); }
    // Values in [0, 255] (NaN: 0x80000000, which the saturating packs make 0) to bytes.
    static void store_bytes(uint8_t* out, F v) {
        const __m256i value = _mm256_cvttps_epi32(v);
        const __m256i words = _mm256_packus_epi32(value, value);  // per 128-bit half: 4 values twice
        const __m256i bytes = _mm256_packus_epi16(words, words);
        const uint32_t low = uint32_t(_mm_cvtsi128_si32(_mm256_castsi256_si128(bytes)));
        const uint32_t high = uint32_t(_mm_cvtsi128_si32(_mm256_extracti128_si256(bytes, 1)));
        std::memcpy(out, &low, 4);
        std::memcpy(out + 4, &high, 4);
    }
};

#include "render/shade_kernels.hpp"

// v / sqrt(v.v) where v.v > 0, else v: Eigen's normalized() for float 3-vectors.
inline void normalise3(__m256& x, __m256& y, __m256& z) {
    const __m256 norm2 = dot3(x, y, z, x, y, z);
    const __m256 root = _mm256_sqrt_ps(norm2);
    const __m256 positive = _mm256_cmp_ps(norm2, _mm256_setzero_ps(), _CMP_GT_OQ);
    x = _mm256_blendv_ps(x, _mm256_div_ps(x, root), positive);
    y = _mm256_blendv_ps(y, _mm256_div_ps(y, root), positive);
    z = _mm256_blendv_ps(z, _mm256_div_ps(z, root), positive);
}

// -(ray_x[i], ray_y, 1) normalised in double, as float, for the four rays at ray_x.
inline void view_directions(const double* ray_x, __m256d ry, __m128& vx, __m128& vy, __m128& vz) {
    const __m256d rx = _mm256_loadu_pd(ray_x), one = _mm256_set1_pd(1.0);
    // (x x + y y) + z z: Eigen's order for double 3-vectors (see the double dot3 above).
    const __m256d norm2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(rx, rx), _mm256_mul_pd(ry, ry)), one);
    const __m256d root = _mm256_sqrt_pd(norm2), sign = _mm256_set1_pd(-0.0);  // norm2 >= 1: no zero test
    vx = _mm256_cvtpd_ps(_mm256_xor_pd(_mm256_div_pd(rx, root), sign));
    vy = _mm256_cvtpd_ps(_mm256_xor_pd(_mm256_div_pd(ry, root), sign));
    vz = _mm256_cvtpd_ps(_mm256_xor_pd(_mm256_div_pd(one, root), sign));
}

void specular(const HighlightRow& row, const Projector& projector, float* out) {
    const __m256 zero = _mm256_setzero_ps(), min_specular = _mm256_set1_ps(kMinSpecular);
    const __m256d ry = _mm256_set1_pd(row.ray_y);
    size_t i = 0;
    for (; i + 8 <= row.n; i += 8) {
        const __m256 px = _mm256_loadu_ps(row.x + i), py = _mm256_loadu_ps(row.y + i), pz = _mm256_loadu_ps(row.z + i);
        const __m256 pattern = _mm256_loadu_ps(row.pattern + i), strength = _mm256_loadu_ps(row.specular + i);
        const ProjectorLights light = projector_lights(projector, px, py, pz, pattern);
        // The half vector between the light and the view.
        __m128 v[2][3];
        view_directions(row.ray_x + i, ry, v[0][0], v[0][1], v[0][2]);
        view_directions(row.ray_x + i + 4, ry, v[1][0], v[1][1], v[1][2]);
        __m256 hx = _mm256_add_ps(light.x, _mm256_set_m128(v[1][0], v[0][0]));
        __m256 hy = _mm256_add_ps(light.y, _mm256_set_m128(v[1][1], v[0][1]));
        __m256 hz = _mm256_add_ps(light.z, _mm256_set_m128(v[1][2], v[0][2]));
        normalise3(hx, hy, hz);
        const __m256 cosine = _mm256_max_ps(dot3(_mm256_loadu_ps(row.nx + i), _mm256_loadu_ps(row.ny + i),
                                                 _mm256_loadu_ps(row.nz + i), hx, hy, hz),
                                            zero);
        alignas(32) float base[8], raised[8];
        _mm256_store_ps(base, cosine);
        for (int k = 0; k < 8; ++k) raised[k] = std::pow(base[k], row.exponent[i + size_t(k)]);
        const __m256 highlight = _mm256_mul_ps(_mm256_mul_ps(strength, light.irradiance), _mm256_load_ps(raised));
        const __m256 shaded =
            _mm256_and_ps(_mm256_cmp_ps(pattern, zero, _CMP_GT_OQ), _mm256_cmp_ps(strength, min_specular, _CMP_GT_OQ));
        _mm256_storeu_ps(out + i, _mm256_and_ps(highlight, shaded));
    }
    specular_scalar(row, i, projector, out);
}

void clear_texels(const RasterView& view, const uint32_t* map, const double* x, const double* y, const double* z,
                  const uint32_t* own, size_t n, uint8_t* clear) {
    const __m256d ox = _mm256_set1_pd(view.origin.x()), oy = _mm256_set1_pd(view.origin.y()),
                  oz = _mm256_set1_pd(view.origin.z());
    const __m256d fx = _mm256_set1_pd(view.fx), fy = _mm256_set1_pd(view.fy), cx = _mm256_set1_pd(view.cx),
                  cy = _mm256_set1_pd(view.cy);
    const __m256d u_end = _mm256_set1_pd(double(view.width - 1)), v_end = _mm256_set1_pd(double(view.height - 1));
    const __m256d near = _mm256_set1_pd(kRasterNear), zero = _mm256_setzero_pd();
    const __m128i width = _mm_set1_epi32(view.width), none = _mm_set1_epi32(int(kNoTriangle));
    const __m128i one = _mm_set1_epi32(1);
    const int* texels = reinterpret_cast<const int*>(map);
    const size_t map_size = size_t(view.width) * size_t(view.height);
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        const __m256d qx = _mm256_sub_pd(_mm256_loadu_pd(x + i), ox);
        const __m256d qy = _mm256_sub_pd(_mm256_loadu_pd(y + i), oy);
        const __m256d qz = _mm256_sub_pd(_mm256_loadu_pd(z + i), oz);
        const __m256d u = _mm256_add_pd(_mm256_div_pd(_mm256_mul_pd(fx, qx), qz), cx);
        const __m256d v = _mm256_add_pd(_mm256_div_pd(_mm256_mul_pd(fy, qy), qz), cy);
        __m256d inside = _mm256_cmp_pd(qz, near, _CMP_GT_OQ);  // texel_of's tests (false for NaN)
        inside = _mm256_and_pd(inside, _mm256_cmp_pd(u, zero, _CMP_GE_OQ));
        inside = _mm256_and_pd(inside, _mm256_cmp_pd(v, zero, _CMP_GE_OQ));
        inside = _mm256_and_pd(inside, _mm256_cmp_pd(u, u_end, _CMP_LT_OQ));
        inside = _mm256_and_pd(inside, _mm256_cmp_pd(v, v_end, _CMP_LT_OQ));
        int mask = _mm256_movemask_pd(inside);
        if (mask != 0) {
            // Outside lanes read texel 0 and are dropped by the mask.
            const __m128i x0 = _mm256_cvttpd_epi32(_mm256_and_pd(u, inside));
            const __m128i y0 = _mm256_cvttpd_epi32(_mm256_and_pd(v, inside));
            const __m128i top = _mm_add_epi32(_mm_mullo_epi32(y0, width), x0), bottom = _mm_add_epi32(top, width);
            const __m128i mine = _mm_loadu_si128(reinterpret_cast<const __m128i*>(own + i));
            __m128i around[4];
            // Neighbouring points mostly project a texel or so apart on one row of the map:
            // where the four lie within 7 texels of the first, two rows of 8 texels loaded
            // from the map and permuted replace the four gathers.
            const int first = _mm_cvtsi128_si32(top);
            const __m128i offset = _mm_sub_epi32(top, _mm_set1_epi32(first));
            const bool window = mask == 0xF && size_t(first) + size_t(view.width) + 8 <= map_size &&
                                _mm_movemask_epi8(_mm_cmpeq_epi32(_mm_min_epu32(offset, _mm_set1_epi32(6)), offset)) == 0xFFFF;
            if (window) {
                const __m256i at = _mm256_castsi128_si256(offset), next = _mm256_castsi128_si256(_mm_add_epi32(offset, one));
                const __m256i upper = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(texels + first));
                const __m256i lower = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(texels + first + view.width));
                around[0] = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(upper, at));
                around[1] = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(upper, next));
                around[2] = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(lower, at));
                around[3] = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(lower, next));
            } else {
                around[0] = _mm_i32gather_epi32(texels, top, 4);
                around[1] = _mm_i32gather_epi32(texels, _mm_add_epi32(top, one), 4);
                around[2] = _mm_i32gather_epi32(texels, bottom, 4);
                around[3] = _mm_i32gather_epi32(texels, _mm_add_epi32(bottom, one), 4);
            }
            __m128i all = _mm_set1_epi32(-1);
            for (const __m128i t : around)
                all = _mm_and_si128(all, _mm_or_si128(_mm_cmpeq_epi32(t, mine), _mm_cmpeq_epi32(t, none)));
            mask &= _mm_movemask_ps(_mm_castsi128_ps(all));
        }
        for (int k = 0; k < 4; ++k) clear[i + size_t(k)] = uint8_t((mask >> k) & 1);
    }
    clear_texels_scalar(view, map, x, y, z, own, i, n, clear);
}

}  // namespace
}  // namespace avx2
#pragma GCC pop_options

// The AVX-512 rows (F, DQ, BW, VL): the float rows of shade_kernels.hpp in sixteen lanes.
#pragma GCC push_options
#pragma GCC target("avx2,avx512f,avx512dq,avx512bw,avx512vl")
// GCC 12's AVX-512 shift intrinsics start from _mm512_undefined_*() and trip a false
// -Wmaybe-uninitialized (as in stereo/sgm_isa_avx512.cpp).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
namespace avx512 {
namespace {

// mix64 (rng.hpp) in eight lanes: AVX-512DQ multiplies 64-bit lanes in one instruction.
inline __m512i mix64(__m512i x) {
    x = _mm512_add_epi64(x, _mm512_set1_epi64(int64_t(kMix64Increment)));
    x = _mm512_mullo_epi64(_mm512_xor_si512(x, _mm512_srli_epi64(x, 30)), _mm512_set1_epi64(int64_t(kMix64Multiplier1)));
    x = _mm512_mullo_epi64(_mm512_xor_si512(x, _mm512_srli_epi64(x, 27)), _mm512_set1_epi64(int64_t(kMix64Multiplier2)));
    return _mm512_xor_si512(x, _mm512_srli_epi64(x, 31));
}

// hash_normal's sums of the four 16-bit fields of mix64(seed ^ mix64(index)), eight indices,
// as 32-bit integers.
inline __m256i hash_sums(__m512i seed, __m512i index) {
    const __m512i h = mix64(_mm512_xor_si512(seed, mix64(index)));
    const __m512i fields = _mm512_set1_epi64(0x0000FFFF0000FFFFll);
    const __m512i pairs = _mm512_add_epi64(_mm512_and_si512(h, fields), _mm512_and_si512(_mm512_srli_epi64(h, 16), fields));
    return _mm512_cvtepi64_epi32(_mm512_add_epi64(pairs, _mm512_srli_epi64(pairs, 32)));  // the low 32 bits: the sum
}

// hash_normal(seed, index + 2 k) for the sixteen lanes k.
inline __m512 hash_normals(__m512i seed, uint64_t index) {
    const __m512i first = _mm512_add_epi64(_mm512_set1_epi64(int64_t(index)), _mm512_setr_epi64(0, 2, 4, 6, 8, 10, 12, 14));
    const __m512i second = _mm512_add_epi64(first, _mm512_set1_epi64(16));
    const __m512i sums = _mm512_inserti64x4(_mm512_castsi256_si512(hash_sums(seed, first)), hash_sums(seed, second), 1);
    return _mm512_mul_ps(_mm512_sub_ps(_mm512_cvtepi32_ps(sums), _mm512_set1_ps(kHashNormalMean)),
                         _mm512_set1_ps(kHashNormalScale));
}

// The lane traits of shade_kernels.hpp: sixteen floats, with mask registers.
struct Lanes {
    static constexpr size_t kLanes = 16;
    using F = __m512;
    using I = __m512i;
    using M = __mmask16;
    static F set1(float v) { return _mm512_set1_ps(v); }
    static F load(const float* p) { return _mm512_loadu_ps(p); }
    static void store(float* p, F v) { _mm512_storeu_ps(p, v); }
    static F add(F a, F b) { return _mm512_add_ps(a, b); }
    static F sub(F a, F b) { return _mm512_sub_ps(a, b); }
    static F mul(F a, F b) { return _mm512_mul_ps(a, b); }
    static F div(F a, F b) { return _mm512_div_ps(a, b); }
    static F max(F a, F b) { return _mm512_max_ps(a, b); }
    static F sqrt(F a) { return _mm512_sqrt_ps(a); }
    static F floor(F a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
    // std::clamp's selections, in its order: hi where hi < v, then lo where v < lo.
    static F clamp(F v, F lo, F hi) { return select(lt(v, lo), select(lt(hi, v), v, hi), lo); }
    static M lt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
    static M gt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
    static M ge(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
    static M eq(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_EQ_OQ); }
    static M both(M a, M b) { return M(a & b); }
    static bool any(M m) { return m != 0; }
    static F keep(F v, M m) { return _mm512_maskz_mov_ps(m, v); }          // v where m, else +0
    static F select(M m, F a, F b) { return _mm512_mask_blend_ps(m, a, b); }  // b where m, else a
    static I set1i(int v) { return _mm512_set1_epi32(v); }
    static I loadi(const uint32_t* p) { return _mm512_loadu_si512(p); }
    static I truncate(F a) { return _mm512_cvttps_epi32(a); }
    static F to_float(I a) { return _mm512_cvtepi32_ps(a); }
    static I addi(I a, I b) { return _mm512_add_epi32(a, b); }
    static I subi(I a, I b) { return _mm512_sub_epi32(a, b); }
    static I andi(I a, I b) { return _mm512_and_si512(a, b); }
    static I mullo(I a, I b) { return _mm512_mullo_epi32(a, b); }
    template <int kBits> static I shl(I a) { return _mm512_slli_epi32(a, kBits); }
    template <int kBits> static I shr(I a) { return _mm512_srli_epi32(a, kBits); }
    static M eqi(I a, I b) { return _mm512_cmpeq_epi32_mask(a, b); }
    static bool all_at_most(I a, int v) { return _mm512_cmpgt_epi32_mask(a, set1i(v)) == 0; }
    static bool all_equal(I a, int v) { return _mm512_cmpeq_epi32_mask(a, set1i(v)) == 0xFFFF; }
    static int hmin(I a) { return _mm512_reduce_min_epi32(a); }
    static F gather(const float* base, I index) { return _mm512_i32gather_ps(index, base, 4); }
    static I gather_bytes4(const uint8_t* base, I offset) { return _mm512_i32gather_epi32(offset, base, 1); }
    static F permute(F table, I index) { return _mm512_permutexvar_ps(index, table); }  // table[index]
    static F hash_normals(uint64_t seed, uint64_t index) { return avx512::hash_normals(_mm512_set1_epi64(int64_t(seed)), index); }
    // Values in [0, 255] to bytes (NaN: 0x80000000, whose low byte 0 the AVX2 packs give too).
    static void store_bytes(uint8_t* out, F v) {
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm512_cvtepi32_epi8(_mm512_cvttps_epi32(v)));
    }
};

#include "render/shade_kernels.hpp"

}  // namespace
}  // namespace avx512
#pragma GCC diagnostic pop
#pragma GCC pop_options

void ray_hits_row(const RowRays& rays, const int* column, const uint32_t* triangle, size_t n, const RowPoints& out,
                  ShadeIsa isa) {
    if (isa != ShadeIsa::kScalar) avx2::ray_hits(rays, column, triangle, n, out);
    else ray_hits_scalar(rays, column, triangle, 0, n, out);
}

void albedo_row(const AlbedoRow& row, float* out, ShadeIsa isa) {
    if (isa == ShadeIsa::kAvx512) avx512::albedo(row, out);
    else if (isa == ShadeIsa::kAvx2) avx2::albedo(row, out);
    else albedo_scalar(row, 0, out);
}

void pattern_row(const Projector& projector, const float* x, const float* y, const float* z, size_t n, float* out,
                 ShadeIsa isa) {
    if (isa == ShadeIsa::kAvx512) avx512::pattern(projector, x, y, z, n, out);
    else if (isa == ShadeIsa::kAvx2) avx2::pattern(projector, x, y, z, n, out);
    else pattern_scalar(projector, x, y, z, n, out);
}

void diffuse_radiance_row(const SurfaceRow& row, const Projector& projector, const RenderSettings& settings,
                          float* out, ShadeIsa isa) {
    if (isa == ShadeIsa::kAvx512) avx512::diffuse_radiance(row, projector, settings, out);
    else if (isa == ShadeIsa::kAvx2) avx2::diffuse_radiance(row, projector, settings, out);
    else diffuse_radiance_scalar(row, 0, projector, settings, out);
}

void specular_row(const HighlightRow& row, const Projector& projector, float* out, ShadeIsa isa) {
    if (isa != ShadeIsa::kScalar) avx2::specular(row, projector, out);
    else specular_scalar(row, 0, projector, out);
}

void clear_texels_row(const RasterView& view, const uint32_t* map, const double* x, const double* y, const double* z,
                      const uint32_t* own, size_t n, uint8_t* clear, ShadeIsa isa) {
    if (isa != ShadeIsa::kScalar) avx2::clear_texels(view, map, x, y, z, own, n, clear);
    else clear_texels_scalar(view, map, x, y, z, own, 0, n, clear);
}

void sensor_response_row(const float* radiance, uint64_t first_index, size_t n, const RenderSettings& settings,
                         uint8_t* out, ShadeIsa isa) {
    if (isa == ShadeIsa::kAvx512) avx512::sensor_response(radiance, first_index, n, settings, out);
    else if (isa == ShadeIsa::kAvx2) avx2::sensor_response(radiance, first_index, n, settings, out);
    else sensor_response_scalar(radiance, first_index, n, settings, out);
}

void colour_response_row(const float* radiance, uint64_t first_index, size_t n, double exposure,
                         const RenderSettings& settings, uint8_t* out, ShadeIsa isa) {
    if (isa == ShadeIsa::kAvx512) avx512::colour_response(radiance, first_index, n, exposure, settings, out);
    else if (isa == ShadeIsa::kAvx2) avx2::colour_response(radiance, first_index, n, exposure, settings, out);
    else colour_response_scalar(radiance, first_index, n, exposure, settings, out);
}

}  // namespace sgg::detail
