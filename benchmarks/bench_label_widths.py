"""Grasp rectangles against the gripper: over N samples, the width of
each rectangle in metres (its opening in pixels over the projected contact distance, times
the contact distance: where the annotator puts the open fingers), and how many exceed
``annotation.gripper_max_opening``.

    .venv/bin/python benchmarks/bench_label_widths.py --samples 200 [--bin] [--gripper 0.1]
"""

import argparse

import numpy as np

import sgmgrasp


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--bin", action="store_true")
    ap.add_argument("--gripper", type=float, default=0.1, help="annotate.gripper_max_opening, metres")
    args = ap.parse_args()
    config = {"min_objects": 1, "max_objects": 5, "use_bin": args.bin, "matcher": "none",
              "annotation.gripper_max_opening": args.gripper}
    widths, distances = [], []
    with sgmgrasp.Generator(config) as gen:
        for seed in range(args.samples):
            s = gen.generate(seed)
            fx, fy, cx, cy = (s.intrinsics[k] for k in ("fx", "fy", "cx", "cy"))
            for g in s.grasps:
                a, b = np.asarray(g["contact_a"], float), np.asarray(g["contact_b"], float)
                ua = np.array([fx * a[0] / a[2] + cx, fy * a[1] / a[2] + cy])
                ub = np.array([fx * b[0] / b[2] + cx, fy * b[1] / b[2] + cy])
                d = np.linalg.norm(b - a)
                widths.append(g["opening"] / np.linalg.norm(ub - ua) * d)
                distances.append(d)
    widths, distances = np.array(widths), np.array(distances)
    over = widths > args.gripper * (1 + 1e-5)
    print(f"{len(widths)} grasps in {args.samples} samples ({'bin' if args.bin else 'plane'}, 1-5 objects, "
          f"gripper {args.gripper * 1e3:.0f} mm)")
    print(f"rectangle wider than the gripper: {over.sum()} ({100 * over.mean():.2f} %); "
          f"widest {1e3 * widths.max():.1f} mm (contacts {1e3 * distances[widths.argmax()]:.1f} mm apart); "
          f"median {1e3 * np.median(widths):.1f} mm")
    old = distances * 1.2 > args.gripper * (1 + 1e-5)
    print(f"the same contacts under the old rule (rectangle = 1.2 x contact distance, default margin): "
          f"{old.sum()} ({100 * old.mean():.2f} %) wider than the gripper")


if __name__ == "__main__":
    main()
