"""The command line of ``python -m torch_data.train``: its options, and the recipe and
precision they select."""

import argparse
import json

import torch

from .dataset import DEFAULT_SENSOR
from .items import CROP_MODES, INPUTS, check_zoom
from .recipes import RECIPES
from .targets import check_quality_floor
from .training import LR_SCHEDULES

PRECISIONS = ('fp32', 'bf16', 'auto')


def build_parser(description=None):
    import sgmgrasp
    parser = argparse.ArgumentParser(prog='python -m torch_data.train', description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--recipe', default='cpu', choices=sorted(RECIPES),
                        help='training recipe (torch_data.recipes); options below override it')
    data = parser.add_argument_group('data')
    data.add_argument('--seed', type=int, default=0, help='base seed of the training stream')
    data.add_argument('--val-seed', type=int, default=1, help='seed of the held-out set')
    data.add_argument('--sensor', default=DEFAULT_SENSOR, choices=sgmgrasp.SENSORS)
    data.add_argument('--objects', type=int, nargs=2, default=(1, 1), metavar=('MIN', 'MAX'))
    data.add_argument('--crop', type=int, default=None, help='network input size (px)')
    data.add_argument('--crop-mode', default=CROP_MODES[0], choices=CROP_MODES)
    data.add_argument('--bin', action='store_true', help='scenes in a load carrier')
    data.add_argument('--test-families', type=int, nargs='+', default=None,
                      help='held-out family ids (default: torch_data.family_split(0))')
    data.add_argument('--config', type=json.loads, default=None,
                      help='extra native generator config as JSON, e.g. \'{"width": 640}\'')
    data.add_argument('--cache', type=int, default=None,
                      help='generate this many training samples once and reuse them '
                           '(0: a fresh sample per item)')
    data.add_argument('--quality-floor', type=float, default=None,
                      help='quality target of the worst-ranked training rectangle, the best '
                           'being 1 (1: GG-CNN\'s binary map)')
    data.add_argument('--random-fraction', type=float, default=None,
                      help='share of training objects that are random objects (unions of '
                           'random convex pieces); the rest are the training families')
    data.add_argument('--zoom', type=float, nargs=2, default=None, metavar=('MIN', 'MAX'),
                      help='each training crop zoomed by a factor drawn from [MIN, MAX] (a '
                           'change of focal length; 1 1: none)')
    data.add_argument('--inputs', choices=INPUTS, default=None,
                      help='what the network sees: depth (GG-CNN), rgb or rgbd (the colour '
                           'camera\'s image, and the depth registered to it)')
    data.add_argument('--outside-scenes', type=int, default=0,
                      help='after training, score the model on this many scenes of each '
                           'outside-shape set (torch_data.outside); 0 = skip')
    data.add_argument('--val-samples', type=int, default=200,
                      help='size of the fixed held-out validation set')
    data.add_argument('--workers', type=int, default=2, help='DataLoader workers')
    optim = parser.add_argument_group('optimisation')
    optim.add_argument('--epochs', type=int, default=30)
    optim.add_argument('--batches-per-epoch', type=int, default=1000)
    optim.add_argument('--steps', type=int, default=None, help='stop after this many batches')
    optim.add_argument('--eval-every', type=int, default=None,
                       help='validate every N steps (default: every epoch)')
    optim.add_argument('--batch-size', type=int, default=None)
    optim.add_argument('--lr', type=float, default=None)
    optim.add_argument('--positive-weight', type=float, default=None,
                       help='loss weight of labelled pixels (1: GG-CNN\'s loss)')
    optim.add_argument('--width-weight', type=float, default=None,
                       help='loss weight of the width term (1: GG-CNN\'s loss)')
    optim.add_argument('--balance-crops', action=argparse.BooleanOptionalAction, default=None,
                       help='every crop\'s labels weigh the same in the loss (GG-CNN: per pixel)')
    optim.add_argument('--augment', action=argparse.BooleanOptionalAction, default=None,
                       help='train on random symmetries of each crop (the paper: none)')
    optim.add_argument('--lr-schedule', choices=LR_SCHEDULES, default=None,
                       help='learning rate over the run (GG-CNN: constant)')
    optim.add_argument('--precision', default='fp32', choices=PRECISIONS,
                       help='bf16: torch.autocast (fast only on CPUs with AMX or AVX512-BF16); '
                            'auto: bf16 where the CPU or GPU computes it natively, else fp32')
    optim.add_argument('--threads', type=int, default=None,
                       help='torch threads (default: all cores while nothing else runs, else '
                            'the cores the DataLoader workers leave)')
    optim.add_argument('--torch-seed', type=int, default=0, help='seed of the weight init')
    parser.add_argument('--device', default=None, help='default: cuda if available, else cpu')
    parser.add_argument('--out', default='out/train',
                        help='checkpoint/plot directory; a run started again on a folder that '
                             'holds its checkpoint continues it')
    runs = parser.add_argument_group('checkpoints')
    runs.add_argument('--checkpoint-every', type=int, default=500,
                      help='write OUT/checkpoint.pt every N steps (also after the last step '
                           'and on SIGINT/SIGTERM)')
    resume = runs.add_mutually_exclusive_group()
    resume.add_argument('--resume', action='store_true',
                        help='continue the run in OUT; an error if it holds no checkpoint '
                             '(without --resume or --fresh a checkpoint found is continued)')
    resume.add_argument('--fresh', action='store_true',
                        help='start from step 0 even if OUT holds a checkpoint (overwritten)')
    runs.add_argument('--accept-data-change', metavar='REASON', default=None,
                      help='resume although the regenerated training or held-out set hashes '
                           'differ from the checkpoint\'s (every other field must still agree); '
                           'REASON and both hashes are recorded in the run (identity '
                           '"data_changes")')
    parser.add_argument('--no-progress', action='store_true', help='hide the tqdm bars')
    return parser


def resolve_recipe(args):
    """The recipe named by --recipe with the options given explicitly applied."""
    overrides = {name: getattr(args, name) for name in ('crop', 'cache', 'batch_size', 'lr',
                                                       'positive_weight', 'width_weight',
                                                       'balance_crops', 'augment', 'lr_schedule',
                                                       'quality_floor', 'random_fraction', 'zoom',
                                                       'inputs')
                 if getattr(args, name) is not None}
    recipe = RECIPES[args.recipe].with_changes(**overrides)
    recipe = recipe.with_changes(zoom=tuple(recipe.zoom))
    if recipe.cache < 0:
        raise SystemExit("--cache must be >= 0")
    _checked(check_quality_floor, recipe.quality_floor, '--quality-floor')
    if not 0.0 <= recipe.random_fraction <= 1.0:
        raise SystemExit(f"--random-fraction must lie in [0, 1], got {recipe.random_fraction}")
    _checked(check_zoom, recipe.zoom, '--zoom')
    return recipe


def _checked(check, value, flag):
    """The dataset's own check of an option's value, its error an exit naming the flag."""
    try:
        return check(value, flag)
    except ValueError as error:
        raise SystemExit(str(error)) from None


def resolve_precision(precision, device):
    """'auto' -> 'bf16' where bf16 is computed natively (AMX or AVX512-BF16 on the CPU, a GPU
    that supports it), 'fp32' where it would be emulated; other names as they are."""
    if precision != 'auto':
        return precision
    if torch.device(device).type == 'cuda':
        return 'bf16' if torch.cuda.is_bf16_supported() else 'fp32'
    try:
        with open('/proc/cpuinfo') as handle:
            flags = next((line.split(':', 1)[1].split() for line in handle
                          if line.startswith('flags')), [])
    except OSError:
        flags = []
    return 'bf16' if {'avx512_bf16', 'amx_bf16'} & set(flags) else 'fp32'
