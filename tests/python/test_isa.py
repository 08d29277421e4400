"""The same bytes whatever instruction set runs: benchmarks/output_hashes.c, the
fixed list of configs and seeds (plane, bin, 1-3 objects, the Medium mode, OpenCV SGBM,
several views, 2 threads, the room light with supersampling, the standalone matcher), is run
in its own process under every Embree kernel set and every SGM kernel table this CPU has,
through SGMGRASP_ISA / SGMGRASP_SGM_ISA; every run must finish and print the same listing.
The best level of each is the reference run (what this CPU picks by itself).

That reference run must also print the committed listing, tests/data/output_hashes.txt, line
for line, so the bytes are the same across machines as well, on every CPU that runs the tests,
not only across the kernel sets of one. A commit that changes output bytes on purpose
regenerates the listing and says in its message which lines change and why:
    cc -std=c99 -O2 -Ilibsgmgrasp/include benchmarks/output_hashes.c -Lbuild -lsgmgrasp \
       -Wl,-rpath,$PWD/build -o build/output_hashes && build/output_hashes > tests/data/output_hashes.txt
"""
import difflib
import os
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest

from conftest import ROOT

BUILD = os.path.join(ROOT, "build")
LISTING = os.path.join(ROOT, "tests", "data", "output_hashes.txt")
LEVELS = ("sse4.2", "avx", "avx2", "avx512")


def cpu_flags():
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    return set()


def supported_levels(flags):
    need = {"sse4.2": {"sse4_2"}, "avx": {"avx"}, "avx2": {"avx2", "fma", "bmi1", "bmi2"},
            "avx512": {"avx2", "fma", "bmi1", "bmi2", "avx512f", "avx512cd", "avx512dq", "avx512bw",
                       "avx512vl"}}
    return [level for level in LEVELS if need[level] <= flags]


def supported_sgm_tables(flags):
    tables = ["portable"]
    if "avx2" in flags:
        tables.append("avx2")
    if {"avx512f", "avx512bw", "avx512_bitalg", "avx512vbmi"} <= flags:
        tables.append("avx512")
    return tables


def without_above(level):
    """What else such a CPU lacks: glibc's libm and OpenCV dispatch on the CPU too, so their
    wider variants (FMA, AVX2, AVX-512) are switched off through their own variables."""
    glibc = {"sse4.2": "-AVX512F,-AVX2,-FMA,-AVX", "avx": "-AVX512F,-AVX2,-FMA", "avx2": "-AVX512F"}[level]
    opencv = {"sse4.2": "AVX512F,AVX2,FMA3,AVX", "avx": "AVX512F,AVX2,FMA3", "avx2": "AVX512F"}[level]
    return {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=" + glibc, "OPENCV_CPU_DISABLE": opencv}


@pytest.fixture(scope="module")
def output_hashes(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    exe = str(tmp_path_factory.mktemp("isa") / "output_hashes")
    subprocess.run([cc, "-std=c99", "-O2", "-I", os.path.join(ROOT, "libsgmgrasp", "include"),
                    os.path.join(ROOT, "benchmarks", "output_hashes.c"), "-L", BUILD, "-lsgmgrasp",
                    "-Wl,-rpath," + BUILD, "-o", exe], check=True)
    return exe


def run_listings(exe, envs):
    """The listing of each environment, two processes at a time (the machine's 2 cores)."""
    def run(env):
        result = subprocess.run([exe], capture_output=True, text=True, env=dict(os.environ, **env), timeout=900)
        assert result.returncode == 0, f"{env}: exit {result.returncode}\n{result.stderr[-2000:]}"
        return result.stdout.splitlines()
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(run, envs))


@pytest.fixture(scope="module")
def reference_listing(output_hashes):
    """The listing of this CPU's own choice of Embree kernels and SGM table."""
    return run_listings(output_hashes, [{"SGMGRASP_ISA": "native"}])[0]


def listing_difference(expected, got, expected_name, got_name, limit=40):
    """(lines of `expected` not in `got`, lines of `got` not in `expected`, the unified diff
    without context lines, at most `limit` lines of it)."""
    diff = list(difflib.unified_diff(expected, got, expected_name, got_name, lineterm="", n=0))
    body = [line for line in diff if not line.startswith(("+++", "---", "@@"))]
    missing, extra = sum(line[0] == "-" for line in body), sum(line[0] == "+" for line in body)
    shown = diff[:limit] + ([f"... {len(diff) - limit} more diff lines"] if len(diff) > limit else [])
    return missing, extra, "\n".join(shown)


def test_the_listing_is_the_committed_one(reference_listing):
    with open(LISTING) as f:
        committed = f.read().splitlines()
    assert len(committed) > 250
    missing, extra, diff = listing_difference(committed, reference_listing, "tests/data/output_hashes.txt",
                                              "output_hashes on this machine")
    assert missing == extra == 0, (
        f"output_hashes on this CPU ({', '.join(supported_levels(cpu_flags()))}) differs from the "
        f"committed listing: {missing} committed lines not printed, {extra} printed lines not "
        f"committed:\n{diff}\nOutput bytes changed. If that is intended, regenerate "
        "tests/data/output_hashes.txt (see this module's docstring) and say why in the commit message.")


def test_every_kernel_set_gives_the_same_bytes(output_hashes, reference_listing):
    flags = cpu_flags()
    levels, tables = supported_levels(flags), supported_sgm_tables(flags)
    assert "sse4.2" in levels  # the library's baseline (x86-64-v2)
    # Each Embree level with the SGM table such a CPU runs, then each SGM table on its own;
    # the reference is this CPU's own choice of both.
    runs = [dict(SGMGRASP_ISA=level, **without_above(level)) for level in levels[:-1]]
    runs += [{"SGMGRASP_SGM_ISA": table} for table in tables[:-1]]
    reference, listings = reference_listing, run_listings(output_hashes, runs)
    assert len(reference) > 250
    for env, listing in zip(runs, listings):
        differing = [f"{a}  |  {b}" for a, b in zip(reference, listing) if a != b]
        assert len(listing) == len(reference), env
        assert not differing, f"{env}: {len(differing)} lines differ, e.g.\n" + "\n".join(differing[:5])


def test_a_kernel_set_the_cpu_lacks_or_an_unknown_name_is_a_clear_error():
    import sgmgrasp
    for var, value, words in (("SGMGRASP_ISA", "avx1024", "not one of sse4.2, avx, avx2, avx512"),
                              ("SGMGRASP_SGM_ISA", "sse2", "not one of portable, avx2, avx512")):
        old = os.environ.get(var)
        os.environ[var] = value
        try:
            with pytest.raises(ValueError, match=f"{var} = '{value}' is {words}"):
                sgmgrasp.Generator({})
        finally:
            if old is None:
                del os.environ[var]
            else:
                os.environ[var] = old
    missing = [level for level in LEVELS if level not in supported_levels(cpu_flags())]
    if missing:  # only on a CPU without AVX-512 (or AVX2)
        os.environ["SGMGRASP_ISA"] = missing[-1]
        try:
            with pytest.raises(sgmgrasp.SgmGraspError, match="this CPU lacks it"):
                sgmgrasp.Generator({})
        finally:
            del os.environ["SGMGRASP_ISA"]
