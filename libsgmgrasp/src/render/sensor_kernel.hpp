// The sensor's response a row at a time (sensor_response, shading.cpp), written once against
// lane traits `SensorLanes` (kLanes floats per vector: set1, load, add, mul, max, sqrt,
// std::clamp's clamp, hash_normals(seed, index) = hash_normal(seed, index + 2 k) in lane k,
// store_bytes of values in [0, 255], and the tail for the last n % kLanes pixels).
// NOT an ordinary header: shade_rows.cpp includes it inside each instruction set's namespace
// and `#pragma GCC target` region, after that set's SensorLanes, so it compiles for that set.
// Hence no include guard and no includes.

void sensor_response(const float* radiance, uint64_t first_index, size_t n, const RenderSettings& settings,
                     uint8_t* out) {
    using L = SensorLanes;
    const L::F exposure = L::set1(float(settings.exposure) * 255.0f);
    const L::F shot = L::set1(float(settings.shot_noise)), gain = L::set1(float(settings.gain));
    const L::F read = L::set1(float(settings.read_noise));
    const L::F zero = L::set1(0.0f), half = L::set1(0.5f), full = L::set1(255.0f);
    size_t i = 0;
    for (; i + L::kLanes <= n; i += L::kLanes) {
        const uint64_t index = 2 * (first_index + i);  // shot noise at 2 j, read noise at 2 j + 1
        const L::F signal = L::mul(exposure, L::load(radiance + i));
        L::F dn = signal;
        if (settings.shot_noise > 0)
            dn = L::add(dn, L::mul(L::mul(shot, L::sqrt(L::max(signal, zero))), L::hash_normals(settings.noise_seed, index)));
        dn = L::mul(dn, gain);
        if (settings.read_noise > 0) dn = L::add(dn, L::mul(read, L::hash_normals(settings.noise_seed, index + 1)));
        L::store_bytes(out + i, L::clamp(L::add(dn, half), zero, full));
    }
    L::tail(radiance + i, first_index + i, n - i, settings, out + i);
}
