// Which instruction set the library's CPU-dispatched parts run: Embree's kernels (chosen
// by rtcNewDevice's "isa=" option) and the renderer's row kernels (shade_rows.hpp); the
// SGM kernel table follows this choice (stereo/sgm.hpp: sgm_isa_choice). By default all take
// the best this CPU has. The environment variable SGMGRASP_ISA (sse4.2, avx, avx2, avx512 or
// native) caps them at one level, so that tests, and users who want to see what another
// machine runs, can force the kernels of a CPU without AVX-512 or AVX2. Outputs do not depend
// on the choice (the library computes every geometric result in its own code, and the SGM
// tables and the row kernels are bit-identical to their portable code; all tested), only
// speed does. A level this CPU lacks, or an unknown name, is an Error naming the variable,
// the value and what is missing.
#pragma once

#include <string>

namespace sgg::detail {

enum class CpuIsa { kSse42, kAvx, kAvx2, kAvx512 };

// Which code the renderer's per-pixel rows and the rasteriser's spans run (shade_rows.hpp,
// raster.cpp): plain C++, AVX2, or AVX-512 (F, DQ, BW, VL) where a row has an AVX-512 form
// and AVX2 where it has not; all bit-identical.
enum class ShadeIsa { kScalar, kAvx2, kAvx512 };

// The row kernels a CPU of this level runs (AVX2 from kAvx2 up, AVX-512 from kAvx512).
ShadeIsa shade_isa_for(CpuIsa isa);

struct IsaChoice {
    CpuIsa embree;            // the Embree kernel set
    std::string embree_name;  // as rtcNewDevice's isa= option spells it
};

// The choice from SGMGRASP_ISA (read on each call: a context or matcher takes it when it is
// created). Throws Error(kInvalidArgument) for an unknown name and Error(kUnsupported) for a
// level this CPU lacks.
IsaChoice isa_choice();

// The best level of each on this CPU.
CpuIsa native_cpu_isa();
bool cpu_supports(CpuIsa isa);

}  // namespace sgg::detail
