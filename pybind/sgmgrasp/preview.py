"""Preview of seeded samples: left, right, GT depth, SGM depth and mask, with
the grasp rectangles drawn on the left image, plus per-stage timings. With --colour, the
colour camera's image and the depth registered to it lead each row.

    python -m sgmgrasp.preview --out out/preview.png --seeds 0 1 2 --objects 1 3
    python -m sgmgrasp.preview --sensor realsense_d435 --colour --out out/preview_colour.png
"""
import argparse
import os
import time

import numpy as np

from ._core import Generator


def rectangle_corners(g):
    """Corners (x, y) of a grasp rectangle, p0->p1 along the opening axis (GG-CNN's Grasp.as_gr)."""
    c, s = np.cos(g["angle"]), np.sin(g["angle"])
    half_open, half_jaw = g["opening"] / 2, g["jaw"] / 2
    # Image y points down, so an anticlockwise angle has a negative y component.
    axis = np.array([c, -s])
    normal = np.array([s, c])
    centre = np.array([g["center_x"], g["center_y"]])
    p0 = centre - half_open * axis - half_jaw * normal
    p1 = centre + half_open * axis - half_jaw * normal
    p2 = centre + half_open * axis + half_jaw * normal
    p3 = centre - half_open * axis + half_jaw * normal
    return np.array([p0, p1, p2, p3])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/preview.png")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--objects", type=int, nargs=2, default=[1, 3], metavar=("MIN", "MAX"))
    ap.add_argument("--bin", action="store_true", help="drop into a load carrier")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--sensor", default="rc_visard65")
    ap.add_argument("--colour", action="store_true", help="the colour camera too: its image and the registered depth")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    config = {"sensor": args.sensor, "min_objects": args.objects[0], "max_objects": args.objects[1],
              "use_bin": args.bin, "threads": args.threads, "colour": {"enabled": int(args.colour)}}
    rows = []
    t0 = time.perf_counter()
    with Generator(config) as gen:
        for seed in tqdm(args.seeds, desc="generating", unit="sample"):
            rows.append(gen.generate(seed))
    elapsed = time.perf_counter() - t0

    # (title, image of a sample, how it is drawn): 8-bit grey or colour, depth, or the mask.
    panels = [("left + grasps", lambda s: s.left, "grey"), ("right", lambda s: s.right, "grey"),
              ("GT depth", lambda s: s.depth_gt, "depth"), ("SGM depth", lambda s: s.depth, "depth"),
              ("mask", lambda s: s.mask, "mask")]
    if args.colour:
        panels[:0] = [("colour", lambda s: s.colour, "colour"),
                      ("SGM depth, registered", lambda s: s.depth_registered, "depth")]
    left_column = [title for title, _, _ in panels].index("left + grasps")
    fig, axes = plt.subplots(len(rows), len(panels), figsize=(3.2 * len(panels), 2.6 * len(rows)), squeeze=False)
    for r, s in enumerate(rows):
        gt = s.depth_gt
        valid = gt[gt > 0]
        lo, hi = (np.percentile(valid, 1), np.percentile(valid, 99)) if valid.size else (0, 1)
        for c, (ax, (title, image, kind)) in enumerate(zip(axes[r], panels)):
            img = image(s)
            if kind == "grey":
                ax.imshow(img, cmap="gray", vmin=0, vmax=255)
            elif kind == "colour":
                ax.imshow(img)
            elif kind == "depth":
                shown = np.ma.masked_where(img <= 0, img)
                ax.imshow(shown, cmap="viridis", vmin=lo, vmax=hi)
            else:
                ax.imshow(img, cmap="tab10", vmin=0, vmax=10, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(title, fontsize=9)
        for g in s.grasps:
            corners = rectangle_corners(g)
            closed = np.vstack([corners, corners[:1]])
            axes[r][left_column].plot(closed[:2, 0], closed[:2, 1], color="red", lw=1.2)  # opening axis edge
            axes[r][left_column].plot(closed[1:, 0], closed[1:, 1], color="lime", lw=0.8)
        valid_frac = float((s.depth > 0).mean())
        axes[r][0].set_ylabel(f"seed {s.seed}\n{len(s.grasps)} grasps\n{valid_frac:.0%} matched", fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out, dpi=90)

    stages = ["scene", "physics", "render", "match", "annotate", "total"]
    print(f"{'seed':>6} " + " ".join(f"{k:>9}" for k in stages) + "   (ms)")
    for s in rows:
        t = s.timings
        print(f"{s.seed:>6} " + " ".join(f"{t[k]:9.1f}" for k in stages))
    print(f"{len(rows)} samples in {elapsed:.2f} s ({len(rows) / elapsed:.1f} samples/s, {args.threads} threads)")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
