"""What GG-CNN's evaluation gives a perfect network, and a perfect but blurred one.

Feeds each held-out sample's own training target maps (pos, cos 2θ, sin 2θ, width / 150, drawn
as GG-CNN draws them) through GG-CNN's post-processing and IoU rule (``torch_data.evaluation``,
unchanged), first as they are and then smoothed with a Gaussian of sigma 2, 4, 6 px. The sharp
figure is the ceiling of the representation (overlapping rectangles overwrite each other, one
grasp per image); the blurred ones show what a network whose maps are only as sharp as its
features loses. GG-CNN decodes from a stride-12 bottleneck, so its maps are blurred on that
scale whatever the sensor mode, while the rectangles shrink with the image: the same blur costs
more in rc_visard's 320 x 240 Medium mode than at 640 x 480.

    .venv/bin/python benchmarks/label_ceiling.py --samples 150        # both recipes' held-out sets
"""

import argparse

import torch
from tqdm import tqdm

from torch_data.dataset import RcStreamDataset
from torch_data.evaluation import target_ceiling
from torch_data.recipes import RECIPES



def ceiling(dataset, count, sigmas, workers):
    """{sigma: successes} over ``count`` samples of ``dataset`` (0 = the sharp maps)."""
    dataset.length = count
    loader = torch.utils.data.DataLoader(dataset, batch_size=None, num_workers=workers)
    return target_ceiling(tqdm(loader, total=count, leave=False), sigmas)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--samples', type=int, default=150)
    parser.add_argument('--recipes', nargs='+', default=['paper', 'cpu'], choices=sorted(RECIPES))
    parser.add_argument('--sigmas', type=float, nargs='+', default=[0, 2, 4, 6])
    parser.add_argument('--seed', type=int, default=1, help='held-out seed (make run: 1)')
    parser.add_argument('--workers', type=int, default=2)
    args = parser.parse_args(argv)
    if args.samples < 1:
        raise SystemExit('--samples must be >= 1')
    print(f"held-out IoU success of the target maps themselves, {args.samples} held-out scenes "
          f"(family_split(0), seed {args.seed}), GG-CNN's rule")
    print(f"{'recipe':<14}" + ''.join(f"{'sharp' if s == 0 else f'sigma {s:g}':>10}"
                                      for s in args.sigmas))
    results = {}
    for name in args.recipes:
        recipe = RECIPES[name]
        dataset = RcStreamDataset(args.seed, split='test', crop=recipe.crop,
                                  config=recipe.native_config(training=False))
        results[name] = ceiling(dataset, args.samples, args.sigmas, args.workers)
        print(f"{name:<14}" + ''.join(f"{100 * results[name][s] / args.samples:>9.1f}%"
                                      for s in args.sigmas), flush=True)
    return results


if __name__ == '__main__':
    main()
