"""Outside-shape benchmark: a checkpoint's GG-CNN IoU success on meshes that none of the
generator's families made, beside held-out families (``torch_data.outside`` names the source:
pybullet_data's 1000 random compound objects at 8 cm and its household objects at 10 cm).

Every set is scored the same way: one object per scene, the recipe's sensor mode and crop, the
paper's label density, GG-CNN's rule unchanged (one grasp, IoU > 0.25, angle <= 30 deg). Beside
each figure, the labels' own ceiling: their target maps fed through the same rule, sharp and
blurred with a Gaussian of 2 px.

    .venv/bin/python benchmarks/outside_shapes.py out/train/final_statedict.pt          # 500 each
    .venv/bin/python benchmarks/outside_shapes.py CKPT --scenes 100 --sets household --json r.json
"""

import argparse
import json
import os

import torch

from torch_data.dataset import RcStreamDataset
from torch_data.models import load_ggcnn
from torch_data.outside import OUTSIDE_SETS, format_outside, score_outside, score_scenes
from torch_data.recipes import RECIPES


def held_out_families(model, recipe, scenes, seed, workers, device):
    """The same scores on held-out families (family_split(0)), one object per scene."""
    dataset = RcStreamDataset(seed, split='test', objects=(1, 1), crop=recipe.crop,
                              config=recipe.native_config(training=False))
    return score_scenes(model, dataset, scenes, workers, device, 'held-out families')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('checkpoint', help='a GG-CNN state dict (e.g. out/train/final_statedict.pt)')
    parser.add_argument('--recipe', default='cpu', choices=sorted(RECIPES),
                        help="the recipe the checkpoint was trained with (its sensor mode and crop)")
    parser.add_argument('--scenes', type=int, default=500, help='scenes per set')
    parser.add_argument('--sets', nargs='+', default=sorted(OUTSIDE_SETS), choices=sorted(OUTSIDE_SETS))
    parser.add_argument('--seed', type=int, default=101, help='seed of the scored scenes')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--meshes', default='out/outside_meshes', help='folder for the links to the sets')
    parser.add_argument('--json', help='write the results here')
    args = parser.parse_args(argv)
    if args.scenes < 1:
        raise SystemExit('--scenes must be >= 1')
    recipe = RECIPES[args.recipe]
    model = load_ggcnn(torch.load(args.checkpoint, map_location='cpu'))
    results = {'held_out_families': held_out_families(model, recipe, args.scenes, args.seed,
                                                      args.workers, 'cpu')}
    results.update(score_outside(model, recipe, args.sets, args.scenes, args.seed,
                                 os.path.abspath(args.meshes), args.workers, 'cpu'))
    print(f"{args.checkpoint}, recipe {recipe.name}, {args.scenes} one-object scenes per set, "
          f"seed {args.seed}, GG-CNN's IoU rule:")
    print("\n".join(format_outside(results)).replace('outside set held_out_families',
                                                     'held-out families'))
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump({'checkpoint': args.checkpoint, 'recipe': recipe.name,
                       'seed': args.seed, 'results': results}, handle, indent=2)


if __name__ == '__main__':
    main()
