// Deterministic random numbers. Every random choice in the library flows from the
// sample seed through these functions; nothing reads time or global state.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>

namespace sgg::detail {

// SplitMix64 finaliser: a bijective 64-bit mix with full avalanche. (The render's vector rows,
// shade_rows.cpp, repeat its steps with these constants.)
constexpr uint64_t kMix64Increment = 0x9E3779B97F4A7C15ull;
constexpr uint64_t kMix64Multiplier1 = 0xBF58476D1CE4E5B9ull, kMix64Multiplier2 = 0x94D049BB133111EBull;
inline uint64_t mix64(uint64_t x) {
    x += kMix64Increment;
    x = (x ^ (x >> 30)) * kMix64Multiplier1;
    x = (x ^ (x >> 27)) * kMix64Multiplier2;
    return x ^ (x >> 31);
}

// Seed of an independent stream `stream` derived from `seed` (e.g. one per stage).
inline uint64_t derive_seed(uint64_t seed, uint64_t stream) {
    return mix64(mix64(seed) ^ mix64(stream * 0xD1B54A32D192ED03ull + 1));
}

// Counter-based uniform in [0, 1) for per-pixel noise: the value depends only on
// (seed, index), never on the order in which threads visit pixels.
inline float hash_uniform(uint64_t seed, uint64_t index) {
    return float(mix64(seed ^ mix64(index)) >> 40) * (1.0f / 16777216.0f);
}

// Approximately standard normal noise from one counter-based hash: the sum of
// four 16-bit uniforms (Irwin-Hall), rescaled to unit variance. Sensor noise
// needs the right variance, not exact tails, and this is 5x cheaper than
// Box-Muller's log and cos. (The render's vector rows, shade_rows.cpp, repeat these steps.)
constexpr float kHashNormalMean = 4 * 32767.5f;
// A 16-bit uniform has variance 65536^2 / 12, the sum of four 65536^2 / 3: sqrt(3) / 65536
// scales it to unit variance.
constexpr float kHashNormalScale = 1.7320508f / 65536.0f;
inline float hash_normal(uint64_t seed, uint64_t index) {
    const uint64_t h = mix64(seed ^ mix64(index));
    const float sum = float(h & 0xFFFF) + float((h >> 16) & 0xFFFF) + float((h >> 32) & 0xFFFF) + float(h >> 48);
    return (sum - kHashNormalMean) * kHashNormalScale;
}

// Small sequential generator (xoshiro256**), seeded through SplitMix64.
class Rng {
public:
    explicit Rng(uint64_t seed) {
        uint64_t s = seed;
        for (auto& word : state_) {
            s += kMix64Increment;
            word = mix64(s);
        }
    }

    uint64_t next_u64() {
        const uint64_t result = rotl(state_[1] * 5, 7) * 9;
        const uint64_t t = state_[1] << 17;
        state_[2] ^= state_[0];
        state_[3] ^= state_[1];
        state_[1] ^= state_[2];
        state_[0] ^= state_[3];
        state_[2] ^= t;
        state_[3] = rotl(state_[3], 45);
        return result;
    }

    // Uniform double in [0, 1).
    double uniform() { return double(next_u64() >> 11) * (1.0 / 9007199254740992.0); }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    // Uniform integer in [lo, hi] (inclusive); the modulo bias is < 2^-32 for our ranges.
    int64_t uniform_int(int64_t lo, int64_t hi) {
        const uint64_t span = uint64_t(hi - lo) + 1;
        return lo + int64_t(next_u64() % span);
    }
    bool bernoulli(double p) { return uniform() < p; }
    // Standard normal by Box-Muller (one value per call; simple and deterministic).
    double normal() {
        const double u1 = 1.0 - uniform();
        const double u2 = uniform();
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
    }

private:
    static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
    uint64_t state_[4];
};

// A rotation uniform over SO(3), by Shoemake's method (three uniforms).
inline Eigen::Quaterniond uniform_rotation(Rng& rng) {
    const double u1 = rng.uniform(), u2 = rng.uniform() * 2 * M_PI, u3 = rng.uniform() * 2 * M_PI;
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    return Eigen::Quaterniond(b * std::cos(u3), a * std::sin(u2), a * std::cos(u2), b * std::sin(u3));
}

}  // namespace sgg::detail
