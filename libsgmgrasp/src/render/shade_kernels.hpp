// The renderer's float rows (shade_rows.hpp: albedo_row with the support's texture,
// pattern_row, diffuse_radiance_row, sensor_response_row, colour_response_row), written once against lane traits
// `Lanes`: kLanes float lanes F with their masks M and int32 lanes I (the operations are
// those of the Lanes structs in shade_rows.cpp). Each step is one IEEE operation of the
// scalar function the row replaces, in its order; where that function branches, the lanes
// compute both sides and select with the same comparison.
// NOT an ordinary header: shade_rows.cpp includes it inside each instruction set's namespace
// and `#pragma GCC target` region, after that set's Lanes, so it compiles for that set (as
// the SGM kernels are, stereo/sgm_isa_*.cpp). Hence no include guard and no includes.

using F = Lanes::F;
using I = Lanes::I;
using M = Lanes::M;

// One octave of SupportTexture::at's value noise at (px, py), in lattice cells.
inline F octave(const float* lattice, F px, F py) {
    constexpr int kLattice = SupportTexture::kLattice;
    static_assert(kLattice == 256, "the row offset is a shift by 8");
    const F fx = Lanes::floor(px), fy = Lanes::floor(py);
    const I wrap = Lanes::set1i(kLattice - 1), one = Lanes::set1i(1);
    const I ix = Lanes::andi(Lanes::truncate(fx), wrap), iy = Lanes::andi(Lanes::truncate(fy), wrap);
    F v00, v01, v10, v11;
    // Neighbouring pixels mostly fall in one or two cells of the lattice: where the lanes lie
    // within kLanes - 1 columns and 2 rows of the smallest (and neither wraps), three rows of
    // kLanes values loaded and permuted replace the four gathers; the values are the same.
    const int first_x = Lanes::hmin(ix), first_y = Lanes::hmin(iy);
    const I dx = Lanes::subi(ix, Lanes::set1i(first_x)), dy = Lanes::subi(iy, Lanes::set1i(first_y));
    if (first_x <= kLattice - int(Lanes::kLanes) && first_y <= kLattice - 3 &&
        Lanes::all_at_most(dx, int(Lanes::kLanes) - 2) && Lanes::all_at_most(dy, 1)) {
        const float* at = lattice + size_t(first_y) * kLattice + size_t(first_x);
        const F r0 = Lanes::load(at), r1 = Lanes::load(at + kLattice), r2 = Lanes::load(at + 2 * kLattice);
        const I dx1 = Lanes::addi(dx, one);
        const M lower = Lanes::eqi(dy, one);  // the lane's row is first_y + 1
        v00 = Lanes::select(lower, Lanes::permute(r0, dx), Lanes::permute(r1, dx));
        v01 = Lanes::select(lower, Lanes::permute(r0, dx1), Lanes::permute(r1, dx1));
        v10 = Lanes::select(lower, Lanes::permute(r1, dx), Lanes::permute(r2, dx));
        v11 = Lanes::select(lower, Lanes::permute(r1, dx1), Lanes::permute(r2, dx1));
    } else {
        const I jx = Lanes::andi(Lanes::addi(ix, one), wrap), jy = Lanes::andi(Lanes::addi(iy, one), wrap);
        const I row0 = Lanes::shl<8>(iy), row1 = Lanes::shl<8>(jy);
        v00 = Lanes::gather(lattice, Lanes::addi(row0, ix));
        v01 = Lanes::gather(lattice, Lanes::addi(row0, jx));
        v10 = Lanes::gather(lattice, Lanes::addi(row1, ix));
        v11 = Lanes::gather(lattice, Lanes::addi(row1, jx));
    }
    const F ones = Lanes::set1(1.0f);
    const F tx = Lanes::sub(px, fx), ty = Lanes::sub(py, fy);
    const F sx = Lanes::sub(ones, tx), sy = Lanes::sub(ones, ty);
    const F top = Lanes::add(Lanes::mul(v00, sx), Lanes::mul(v01, tx));
    const F bottom = Lanes::add(Lanes::mul(v10, sx), Lanes::mul(v11, tx));
    return Lanes::add(Lanes::mul(top, sy), Lanes::mul(bottom, ty));
}

// SupportTexture::at at the world points (wx, wy).
inline F support_texture(const SupportTexture& texture, F wx, F wy) {
    const F cell = Lanes::set1(texture.cell_m);
    const F u = Lanes::div(wx, cell), v = Lanes::div(wy, cell);
    const F first = octave(texture.lattice.data(), u, v);
    const F scale = Lanes::set1(SupportTexture::kSecondScale);
    const F second = octave(texture.lattice.data(), Lanes::add(Lanes::mul(u, scale), Lanes::set1(SupportTexture::kSecondOffsetX)),
                            Lanes::add(Lanes::mul(v, scale), Lanes::set1(SupportTexture::kSecondOffsetY)));
    const F noise = Lanes::add(Lanes::mul(Lanes::set1(SupportTexture::kFirstWeight), first),
                               Lanes::mul(Lanes::set1(SupportTexture::kSecondWeight), second));
    const F relative = Lanes::add(Lanes::set1(1.0f), Lanes::mul(Lanes::set1(texture.contrast * 2.0f),
                                                                Lanes::sub(noise, Lanes::set1(0.5f))));
    return Lanes::clamp(Lanes::mul(Lanes::set1(texture.albedo), relative), Lanes::set1(0.0f), Lanes::set1(1.0f));
}

// Row r of world_from_camera * (x, y, z): ((m(r,0) x + m(r,1) y) + m(r,2) z) + m(r,3), the
// order of Eigen's product of the affine 4x4 matrix with (x, y, z, 1).
inline F affine_row(const Eigen::Affine3f& m, int r, F x, F y, F z) {
    const F xy = Lanes::add(Lanes::mul(Lanes::set1(m(r, 0)), x), Lanes::mul(Lanes::set1(m(r, 1)), y));
    return Lanes::add(Lanes::add(xy, Lanes::mul(Lanes::set1(m(r, 2)), z)), Lanes::set1(m(r, 3)));
}

void albedo(const AlbedoRow& row, float* out) {
    const F textured_albedo = Lanes::set1(kTexturedAlbedo);
    size_t i = 0;
    for (; i + Lanes::kLanes <= row.n; i += Lanes::kLanes) {
        // Neighbouring hits mostly share a triangle: then a broadcast replaces the gather.
        const I t = Lanes::loadi(row.triangle + i);
        const F material = Lanes::all_equal(t, int(row.triangle[i])) ? Lanes::set1(row.triangle_albedo[row.triangle[i]])
                                                                        : Lanes::gather(row.triangle_albedo, t);
        const M textured = Lanes::eq(material, textured_albedo);
        if (!Lanes::any(textured)) {
            Lanes::store(out + i, material);
            continue;
        }
        const F x = Lanes::load(row.x + i), y = Lanes::load(row.y + i), z = Lanes::load(row.z + i);
        const F texture = support_texture(*row.texture, affine_row(row.world_from_camera, 0, x, y, z),
                                          affine_row(row.world_from_camera, 1, x, y, z));
        Lanes::store(out + i, Lanes::select(textured, material, texture));
    }
    albedo_scalar(row, i, out);
}

void pattern(const Projector& projector, const float* x, const float* y, const float* z, size_t n, float* out) {
    const Vec3f& position = projector.position();
    const F px = Lanes::set1(position.x()), py = Lanes::set1(position.y()), pz = Lanes::set1(position.z());
    const F focal = Lanes::set1(projector.focal()), cx = Lanes::set1(projector.cx()), cy = Lanes::set1(projector.cy());
    const F u_end = Lanes::set1(float(projector.pattern_width() - 1)),
            v_end = Lanes::set1(float(projector.pattern_height() - 1));
    const F near = Lanes::set1(Projector::kNearZ), zero = Lanes::set1(0.0f), ones = Lanes::set1(1.0f);
    const I width = Lanes::set1i(projector.pattern_width()), byte = Lanes::set1i(0xFF);
    const uint8_t* dots = projector.dots();  // read as bytes through 4-byte loads (kDotsPadding)
    size_t i = 0;
    for (; i + Lanes::kLanes <= n; i += Lanes::kLanes) {
        const F qx = Lanes::sub(Lanes::load(x + i), px), qy = Lanes::sub(Lanes::load(y + i), py),
                qz = Lanes::sub(Lanes::load(z + i), pz);
        const F u = Lanes::add(Lanes::div(Lanes::mul(focal, qx), qz), cx);
        const F v = Lanes::add(Lanes::div(Lanes::mul(focal, qy), qz), cy);
        // pattern_at's tests: in front of the projector, inside the pattern (false for NaN).
        M inside = Lanes::gt(qz, near);
        inside = Lanes::both(inside, Lanes::ge(u, zero));
        inside = Lanes::both(inside, Lanes::ge(v, zero));
        inside = Lanes::both(inside, Lanes::lt(u, u_end));
        inside = Lanes::both(inside, Lanes::lt(v, v_end));
        if (!Lanes::any(inside)) {
            Lanes::store(out + i, zero);
            continue;
        }
        // Outside lanes look up dot 0 and are zeroed at the end.
        const F us = Lanes::keep(u, inside), vs = Lanes::keep(v, inside);
        const I iu = Lanes::truncate(us), iv = Lanes::truncate(vs);
        const F tu = Lanes::sub(us, Lanes::to_float(iu)), tv = Lanes::sub(vs, Lanes::to_float(iv));
        const I at0 = Lanes::addi(Lanes::mullo(iv, width), iu);
        const I row0 = Lanes::gather_bytes4(dots, at0), row1 = Lanes::gather_bytes4(dots, Lanes::addi(at0, width));
        const F d00 = Lanes::to_float(Lanes::andi(row0, byte));
        const F d01 = Lanes::to_float(Lanes::andi(Lanes::shr<8>(row0), byte));
        const F d10 = Lanes::to_float(Lanes::andi(row1, byte));
        const F d11 = Lanes::to_float(Lanes::andi(Lanes::shr<8>(row1), byte));
        const F su = Lanes::sub(ones, tu), sv = Lanes::sub(ones, tv);
        const F top = Lanes::add(Lanes::mul(d00, su), Lanes::mul(d01, tu));
        const F bottom = Lanes::add(Lanes::mul(d10, su), Lanes::mul(d11, tu));
        Lanes::store(out + i, Lanes::keep(Lanes::add(Lanes::mul(top, sv), Lanes::mul(bottom, tv)), inside));
    }
    pattern_scalar(projector, x + i, y + i, z + i, n - i, out + i);
}

// x0 * y0 + (x1 * y1 + x2 * y2): the order in which Eigen sums the dot product and the
// squared norm of float 3-vectors (its reduction pairs the last two terms).
inline F dot3(F x0, F x1, F x2, F y0, F y1, F y2) {
    return Lanes::add(Lanes::mul(x0, y0), Lanes::add(Lanes::mul(x1, y1), Lanes::mul(x2, y2)));
}

// projector_light (shading.cpp) for kLanes points: the unit direction to the projector and
// the irradiance of a dot of strength `pattern`, normalised to kReferenceDistanceM.
struct ProjectorLights {
    F x, y, z, irradiance;
};

inline ProjectorLights projector_lights(const Projector& projector, F px, F py, F pz, F pattern) {
    const Vec3f& position = projector.position();
    const F tx = Lanes::sub(Lanes::set1(position.x()), px), ty = Lanes::sub(Lanes::set1(position.y()), py),
            tz = Lanes::sub(Lanes::set1(position.z()), pz);
    const F dist2 = dot3(tx, ty, tz, tx, ty, tz);
    const F root = Lanes::sqrt(dist2);
    const F power = Lanes::set1(float(projector.power())), reference2 = Lanes::set1(kReferenceDistance2);
    return {Lanes::div(tx, root), Lanes::div(ty, root), Lanes::div(tz, root),
            Lanes::div(Lanes::mul(Lanes::mul(power, pattern), reference2), dist2)};
}

void diffuse_radiance(const SurfaceRow& row, const Projector& projector, const RenderSettings& settings, float* out) {
    const Vec3f room_light = settings.second_light_position.cast<float>();
    const F rx = Lanes::set1(room_light.x()), ry = Lanes::set1(room_light.y()), rz = Lanes::set1(room_light.z());
    const F room_power = Lanes::set1(float(settings.second_light_power));
    const F reference2 = Lanes::set1(kReferenceDistance2), ambient = Lanes::set1(float(settings.ambient));
    const F zero = Lanes::set1(0.0f);
    size_t i = 0;
    for (; i + Lanes::kLanes <= row.n; i += Lanes::kLanes) {
        const F px = Lanes::load(row.x + i), py = Lanes::load(row.y + i), pz = Lanes::load(row.z + i);
        const F nx = Lanes::load(row.nx + i), ny = Lanes::load(row.ny + i), nz = Lanes::load(row.nz + i);
        const F pattern = Lanes::load(row.pattern + i), cosine = Lanes::load(row.second_cosine + i);
        // The projector term (lanes without the pattern: 0).
        const ProjectorLights light = projector_lights(projector, px, py, pz, pattern);
        const F facing = Lanes::max(dot3(nx, ny, nz, light.x, light.y, light.z), zero);
        const F projector_term = Lanes::keep(Lanes::mul(light.irradiance, facing), Lanes::gt(pattern, zero));
        // The room light (lanes it does not reach: 0).
        const F sx = Lanes::sub(rx, px), sy = Lanes::sub(ry, py), sz = Lanes::sub(rz, pz);
        const F room2 = dot3(sx, sy, sz, sx, sy, sz);
        const F second = Lanes::keep(Lanes::div(Lanes::mul(Lanes::mul(room_power, cosine), reference2), room2),
                                     Lanes::gt(cosine, zero));
        const F lighting = Lanes::add(Lanes::add(ambient, projector_term), second);
        Lanes::store(out + i, Lanes::mul(Lanes::load(row.albedo + i), lighting));
    }
    diffuse_radiance_scalar(row, i, projector, settings, out);
}

// noisy_digital_numbers (shading.hpp) for the lanes of radiance[0 .. kLanes), the first of
// them at noise index `first_index`.
struct DigitalNumbers {
    DigitalNumbers(double exposure_setting, double gain_setting, const RenderSettings& s)
        : settings(s), exposure(Lanes::set1(float(exposure_setting) * 255.0f)),
          shot(Lanes::set1(float(s.shot_noise))), gain(Lanes::set1(float(gain_setting))),
          read(Lanes::set1(float(s.read_noise))) {}
    F operator()(const float* radiance, uint64_t first_index) const {
        const uint64_t index = 2 * first_index;  // shot noise at 2 j, read noise at 2 j + 1
        const F signal = Lanes::mul(exposure, Lanes::load(radiance));
        F dn = signal;
        if (settings.shot_noise > 0)
            dn = Lanes::add(dn, Lanes::mul(Lanes::mul(shot, Lanes::sqrt(Lanes::max(signal, Lanes::set1(0.0f)))),
                                           Lanes::hash_normals(settings.noise_seed, index)));
        dn = Lanes::mul(dn, gain);
        if (settings.read_noise > 0) dn = Lanes::add(dn, Lanes::mul(read, Lanes::hash_normals(settings.noise_seed, index + 1)));
        return dn;
    }
    const RenderSettings& settings;
    F exposure, shot, gain, read;
};

void sensor_response(const float* radiance, uint64_t first_index, size_t n, const RenderSettings& settings,
                     uint8_t* out) {
    const DigitalNumbers digital_numbers(settings.exposure, settings.gain, settings);
    const F zero = Lanes::set1(0.0f), half = Lanes::set1(0.5f), full = Lanes::set1(255.0f);
    size_t i = 0;
    for (; i + Lanes::kLanes <= n; i += Lanes::kLanes)
        Lanes::store_bytes(out + i, Lanes::clamp(Lanes::add(digital_numbers(radiance + i, first_index + i), half), zero, full));
    sensor_response_scalar(radiance + i, first_index + i, n - i, settings, out + i);
}

// colour_response: the digital numbers without gain, then the square-root encoding of the
// clamped linear value.
void colour_response(const float* radiance, uint64_t first_index, size_t n, double exposure_setting,
                     const RenderSettings& settings, uint8_t* out) {
    const DigitalNumbers digital_numbers(exposure_setting, 1.0, settings);
    const F zero = Lanes::set1(0.0f), one = Lanes::set1(1.0f), half = Lanes::set1(0.5f), full = Lanes::set1(255.0f);
    size_t i = 0;
    for (; i + Lanes::kLanes <= n; i += Lanes::kLanes) {
        const F linear = Lanes::clamp(Lanes::div(digital_numbers(radiance + i, first_index + i), full), zero, one);
        Lanes::store_bytes(out + i, Lanes::add(Lanes::mul(full, Lanes::sqrt(linear)), half));
    }
    colour_response_scalar(radiance + i, first_index + i, n - i, exposure_setting, settings, out + i);
}
