"""Our SGM path counts against OpenCV StereoSGBM's modes on a real stereo pair.

The pair is Middlebury 2014's Motorcycle at the quarter size scikit-image ships
(skimage.data.stereo_motorcycle: 741 x 500, ground-truth disparities 7-60 px, about 7 % of
the pixels without ground truth), so it needs no download. Both matchers get the same
grey images, 64 disparities and 2 threads; each is the library's own matcher handle
(sgmgrasp.Matcher), with the rest of its parameters at the library's defaults. The
matchers run interleaved, round by round, so a slow spell of this shared machine hits all
of them alike; ms is the median over the rounds.

Scored on the pixels with finite ground truth right of the left strip (x >= 64, where every
disparity can be matched), as Middlebury's evaldisp does: density = valid estimates /
evaluated pixels, bad-n = |d - gt| > n among the valid estimates, and totbad-2 = (invalid +
bad-2) / evaluated, so that a denser result is not hidden behind a lower bad-n.

    .venv/bin/python benchmarks/sgm_real_pair.py [--rounds 7] [--threads 2]
"""
import argparse
import statistics
import time

import numpy as np
import skimage.data
from skimage.color import rgb2gray

import sgmgrasp

DISPARITIES = 64

MATCHERS = [
    ("ours, 8 paths", {"matcher": "sgm", "sgm": {"paths": 8}}),
    ("ours, 5 paths (one sweep)", {"matcher": "sgm", "sgm": {"paths": 5}}),
    ("ours, 4 paths", {"matcher": "sgm", "sgm": {"paths": 4}}),
    ("ours, 3 paths (one sweep)", {"matcher": "sgm", "sgm": {"paths": 3}}),
    ("OpenCV SGBM_3WAY", {"matcher": "opencv_sgbm", "sgbm": {"mode": "sgbm_3way"}}),
    ("OpenCV SGBM", {"matcher": "opencv_sgbm", "sgbm": {"mode": "sgbm"}}),
    ("OpenCV HH", {"matcher": "opencv_sgbm", "sgbm": {"mode": "hh"}}),
]


def motorcycle():
    left, right, disparity = skimage.data.stereo_motorcycle()
    grey = lambda rgb: np.ascontiguousarray(np.round(rgb2gray(rgb) * 255).astype(np.uint8))
    return grey(left), grey(right), disparity.astype(np.float32)


def score(disparity, gt):
    evaluated = np.isfinite(gt)
    evaluated[:, :DISPARITIES] = False
    valid = evaluated & (disparity > 0)
    error = np.abs(disparity[valid] - gt[valid])
    n, v = int(evaluated.sum()), int(valid.sum())
    return {
        "density": v / n,
        "bad1": float((error > 1).mean()),
        "bad2": float((error > 2).mean()),
        "totbad2": (n - v + int((error > 2).sum())) / n,
        "evaluated": n,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    left, right, gt = motorcycle()
    matchers = []
    for name, config in MATCHERS:
        config = dict(config, threads=args.threads)
        key = "sgm" if config["matcher"] == "sgm" else "sgbm"
        config[key] = dict(config[key], num_disparities=DISPARITIES)
        matchers.append((name, sgmgrasp.Matcher(config)))
    times = {name: [] for name, _ in matchers}
    results = {}
    for name, m in matchers:  # warm-up, and the scores (the output is deterministic)
        results[name] = score(m.compute(left, right), gt)
    for _ in range(args.rounds):
        for name, m in matchers:
            t0 = time.perf_counter()
            m.compute(left, right)
            times[name].append(1e3 * (time.perf_counter() - t0))
    print(f"Middlebury 2014 Motorcycle (quarter size, {left.shape[1]}x{left.shape[0]}), {DISPARITIES} disparities, "
          f"{args.threads} threads, median of {args.rounds} interleaved rounds; "
          f"{results[MATCHERS[0][0]]['evaluated']} evaluated pixels")
    print(f"| matcher | ms | density | bad-1 | bad-2 | totbad-2 |")
    print("|---|---|---|---|---|---|")
    for name, _ in matchers:
        r = results[name]
        print(f"| {name} | {statistics.median(times[name]):.1f} | {100 * r['density']:.2f} % | "
              f"{100 * r['bad1']:.2f} % | {100 * r['bad2']:.2f} % | {100 * r['totbad2']:.2f} % |")


if __name__ == "__main__":
    main()
