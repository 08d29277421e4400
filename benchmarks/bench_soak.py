"""Soak: resident memory (RSS) while one Generator makes many samples; a leak shows as a
rising line. Not part of make test.

    .venv/bin/python benchmarks/bench_soak.py                  # 3000 samples, 320x240, bin, 1-4 objects
    .venv/bin/python benchmarks/bench_soak.py --samples 300 --matcher opencv_sgbm

Prints RSS every --every samples and the growth between the first and the second half
(the first samples warm up allocators and caches); exits 1 if the second half grew by more
than --max-growth-mb.
"""
import argparse
import os
import resource
import sys
import time

from torch_data.recipes import MEDIUM_INTRINSICS

import sgmgrasp


def rss_mb():
    with open(f"/proc/{os.getpid()}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--samples", type=int, default=3000)
    p.add_argument("--every", type=int, default=100)
    p.add_argument("--matcher", default="sgm", choices=("none", "sgm", "opencv_sgbm"))
    p.add_argument("--views", type=int, default=1, help="views_per_scene")
    p.add_argument("--max-growth-mb", type=float, default=20.0)
    args = p.parse_args(argv)
    config = {**MEDIUM_INTRINSICS, "sgm.num_disparities": 64, "sgbm.num_disparities": 64, "matcher": args.matcher,
              "use_bin": 1, "min_objects": 1, "max_objects": 4, "views_per_scene": args.views}
    points = []
    started = time.perf_counter()
    with sgmgrasp.Generator(config) as gen:
        for seed in range(args.samples):
            s = gen.generate(seed)
            _ = (s.depth, s.grasps, s.objects)
            del s
            if (seed + 1) % args.every == 0 or seed == 0:
                points.append((seed + 1, rss_mb()))
                print(f"{seed + 1:6d} samples  RSS {points[-1][1]:8.1f} MB  "
                      f"{time.perf_counter() - started:7.1f} s", flush=True)
    half = [mb for n, mb in points if n >= args.samples // 2]
    growth = (points[-1][1] - half[0]) if half else 0.0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"RSS first {points[0][1]:.1f} MB, at half {half[0] if half else 0:.1f} MB, last {points[-1][1]:.1f} MB, "
          f"peak {peak:.1f} MB; growth over the second half {growth:+.1f} MB")
    return 1 if growth > args.max_growth_mb else 0


if __name__ == "__main__":
    sys.exit(main())
