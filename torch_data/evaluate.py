"""Score a GG-CNN on the held-out families and the outside-shape sets
(``python -m torch_data.evaluate CHECKPOINT``).

CHECKPOINT is a training run's ``checkpoint.pt`` (its recipe is read from it), a state dict
such as ``final_statedict.pt`` (give ``--recipe``), or the name of a model shipped with
torch_data (``torch_data.pretrained``; its model card names the recipe). The network is built
strictly as GG-CNN's class with the checkpoint's channel counts (``models.load_ggcnn``). The
held-out set is the one ``torch_data.train`` scores: ``--val-samples`` scenes of the held-out
families of ``family_split(0)`` from ``--val-seed``, at the paper's label density, in the
recipe's sensor mode and crop, scored with GG-CNN's IoU rule; then ``--outside-scenes`` scenes
of each outside-shape set (``torch_data.outside``) beside the labels' own ceiling.
"""

import argparse
import json
import os

import torch

from .cache import CachedSamples, make_loader
from .items import INPUT_CHANNELS
from .evaluation import evaluate_held_out
from .models import load_ggcnn
from .outside import OUTSIDE_SETS, format_outside, score_outside
from .pretrained import PRETRAINED, load_pretrained
from .recipes import RECIPES, Recipe


def held_out_dataset(recipe, seed, *, sensor='rc_visard65', objects=(1, 1), crop_mode='center',
                     bin=False, test_families=None, config=None):
    """The held-out stream a run of ``recipe`` is scored on (the paper's label density)."""
    from .dataset import RcStreamDataset
    return RcStreamDataset(seed, split='test', sensor=sensor, objects=tuple(objects),
                           crop=recipe.crop, crop_mode=crop_mode, bin=bin,
                           test_families=test_families, inputs=recipe.inputs,
                           config={**recipe.native_config(training=False), **(config or {})})


def recipe_of_identity(identity):
    """The Recipe a training checkpoint's identity records (lists back to tuples)."""
    fields = {key: tuple(value) if isinstance(value, list) else value
              for key, value in identity['recipe'].items()}
    return Recipe(**fields)


def inputs_of(model):
    """What a GG-CNN sees ('depth', 'rgb' or 'rgbd'), from its input channel count."""
    channels = model.conv1.in_channels
    for inputs, count in INPUT_CHANNELS.items():
        if count == channels:
            return inputs
    raise SystemExit(f"a GG-CNN of {channels} input channels takes none of the stream's inputs "
                     f"({', '.join(f'{k}: {v}' for k, v in INPUT_CHANNELS.items())})")


def load_model(source, recipe_name=None):
    """(GG-CNN, its Recipe) from a checkpoint path or a shipped model's name; a state dict's or
    shipped model's recipe sees what its network takes (its input channels)."""
    if source in PRETRAINED and not os.path.exists(source):
        model, card = load_pretrained(source)
        return model, RECIPES[card['recipe']].with_changes(inputs=inputs_of(model))
    if not os.path.exists(source):
        raise SystemExit(f"{source}: no such file, nor a shipped model "
                         f"({', '.join(sorted(PRETRAINED)) or 'none shipped'})")
    state = torch.load(source, map_location='cpu', weights_only=False)
    if isinstance(state, dict) and 'model' in state and 'identity' in state:
        recipe = recipe_of_identity(state['identity'])
        if recipe_name and recipe_name != recipe.name:
            raise SystemExit(f"{source} was trained with recipe {recipe.name!r}, not "
                             f"{recipe_name!r}")
        return load_ggcnn(state['model']), recipe
    if recipe_name is None:
        raise SystemExit(f"{source} is a plain state dict: name its recipe with --recipe")
    model = load_ggcnn(state)
    return model, RECIPES[recipe_name].with_changes(inputs=inputs_of(model))


def score(model, recipe, *, val_seed=1, val_samples=1000, outside_scenes=500, workers=2,
          device='cpu', progress=True, meshes='out/outside_meshes', config=None):
    """{'held_out': figures, 'outside': {set: figures}} of ``model`` (see the module doc);
    ``config``: extra native generator config of the held-out set, as train's --config."""
    held_out = CachedSamples(held_out_dataset(recipe, val_seed, config=config), val_samples,
                             workers, 'held-out set', progress)
    figures = evaluate_held_out(model.to(device, memory_format=torch.channels_last),
                                make_loader(held_out, 16, 0), device)
    figures.pop('samples')
    result = {'held_out': figures}
    if outside_scenes:
        result['outside'] = score_outside(model, recipe, OUTSIDE_SETS, outside_scenes, val_seed,
                                          meshes, workers, device, progress)
    return result


def format_score(result):
    held_out = result['held_out']
    lines = [f"held-out IoU success: {held_out['correct']}/{held_out['total']} = "
             f"{100 * held_out['iou_success']:.1f}%"]
    return lines + format_outside(result.get('outside', {}))


def main(argv=None):
    parser = argparse.ArgumentParser(prog='python -m torch_data.evaluate', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('checkpoint', help='checkpoint.pt, a state dict, or a shipped model')
    parser.add_argument('--recipe', choices=sorted(RECIPES), default=None,
                        help='the recipe of a plain state dict')
    parser.add_argument('--crop', type=int, default=None,
                        help="network input size (default: the recipe's)")
    parser.add_argument('--val-seed', type=int, default=1)
    parser.add_argument('--val-samples', type=int, default=1000)
    parser.add_argument('--outside-scenes', type=int, default=500, help='0 = skip')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--config', type=json.loads, default=None,
                        help='extra native generator config of the held-out set as JSON (the '
                             'training run\'s --config)')
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    parser.add_argument('--json', default=None, help='also write the figures to this file')
    parser.add_argument('--no-progress', action='store_true')
    args = parser.parse_args(argv)
    if args.val_samples < 1 or args.outside_scenes < 0 or args.workers < 0 or \
            (args.crop is not None and args.crop < 1):
        raise SystemExit("--val-samples and --crop must be >= 1, --outside-scenes and "
                         "--workers >= 0")
    model, recipe = load_model(args.checkpoint, args.recipe)
    if args.crop is not None:
        recipe = recipe.with_changes(crop=args.crop)
    result = score(model, recipe, val_seed=args.val_seed, val_samples=args.val_samples,
                   outside_scenes=args.outside_scenes, workers=args.workers,
                   device=args.device, progress=not args.no_progress, config=args.config)
    result['recipe'] = recipe.name
    print(f"{args.checkpoint} (recipe {recipe.name}):")
    print("\n".join(format_score(result)))
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump(result, handle, indent=2)
    return result


if __name__ == '__main__':
    main()
