#include "core/isa.hpp"

#include <cstdlib>

#include "core/error.hpp"

namespace sgg::detail {

namespace {

struct Level {
    const char* name;
    CpuIsa isa;
};
// Embree's own names for its kernel sets (rtcNewDevice "isa="), lowest first.
constexpr Level kLevels[] = {{"sse4.2", CpuIsa::kSse42}, {"avx", CpuIsa::kAvx}, {"avx2", CpuIsa::kAvx2},
                             {"avx512", CpuIsa::kAvx512}};

const char* name_of(CpuIsa isa) {
    for (const Level& l : kLevels)
        if (l.isa == isa) return l.name;
    return "?";
}

std::string env(const char* name) {
    const char* v = std::getenv(name);
    return v ? std::string(v) : std::string();
}

}  // namespace

bool cpu_supports(CpuIsa isa) {
    switch (isa) {
        case CpuIsa::kSse42: return __builtin_cpu_supports("sse4.2");
        case CpuIsa::kAvx: return __builtin_cpu_supports("avx");
        // Embree's AVX2 kernels also use FMA3 and BMI1/2.
        case CpuIsa::kAvx2:
            return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                   __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
        // Embree's AVX-512 kernels are its Skylake-X set: F, CD, DQ, BW and VL.
        case CpuIsa::kAvx512:
            return cpu_supports(CpuIsa::kAvx2) && __builtin_cpu_supports("avx512f") &&
                   __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512dq") &&
                   __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
    }
    return false;
}

CpuIsa native_cpu_isa() {
    CpuIsa best = CpuIsa::kSse42;
    for (const Level& l : kLevels)
        if (cpu_supports(l.isa)) best = l.isa;
    return best;
}

ShadeIsa shade_isa_for(CpuIsa isa) {
    if (isa >= CpuIsa::kAvx512) return ShadeIsa::kAvx512;
    return isa >= CpuIsa::kAvx2 ? ShadeIsa::kAvx2 : ShadeIsa::kScalar;
}

IsaChoice isa_choice() {
    IsaChoice choice;
    choice.embree = native_cpu_isa();
    const std::string requested = env("SGMGRASP_ISA");
    if (!requested.empty() && requested != "native") {
        bool known = false;
        for (const Level& l : kLevels)
            if (requested == l.name) {
                choice.embree = l.isa;
                known = true;
            }
        if (!known)
            throw Error(kInvalidArgument, "SGMGRASP_ISA = '" + requested +
                                              "' is not one of sse4.2, avx, avx2, avx512, native");
        if (!cpu_supports(choice.embree))
            throw Error(kUnsupported, "SGMGRASP_ISA = '" + requested + "': this CPU lacks it (its best is " +
                                          name_of(native_cpu_isa()) + ")");
    }
    choice.embree_name = name_of(choice.embree);
    return choice;
}

}  // namespace sgg::detail
