"""Training recipes: the paper's, and the CPU recipe the main job uses.

A recipe fixes what GG-CNN is trained on and how: the sensor mode and crop, the *training*
labels (the annotator's pruning tiles and the order the target maps are drawn in), the loss
weighting, the learning rate, the batch size, and whether training samples are streamed fresh or
generated once and reused. It never touches the evaluation: held-out samples are annotated with
the paper's label density, cropped with the same crop rule as the training samples, and scored
with GG-CNN's IoU rule (``torch_data.evaluation``), whatever the recipe.

* ``paper``: section IV-A of the paper with GG-CNN's defaults (Adam 1e-3, batch 8, the summed
  MSE loss), the annotator's default 16 x 12 tiles, the sensor's 640 x 480 and GG-CNN's 300 px
  crop, and a fixed set of 12,000 training images (the paper's rc_49 split) reused every epoch.
* ``paper_medium``: the same recipe in the sensor mode and crop of ``cpu``, so that a same-run
  comparison with ``cpu`` measures the training changes alone.
* ``cpu``: what trains on a 2-core machine within minutes; its ``changes`` list every
  difference from ``paper``, the one place of that prose (benchmarks/recipe_changes.py writes
  them into docs/training.md, "Recipes", which has the measured comparison).
"""

import inspect
from dataclasses import dataclass, field, replace

from .dataset import INPUT_CHANNELS, RcStreamDataset
from .models import FILTER_SIZES, GGCNN
from .training import train


def _defaults(function):
    return {name: parameter.default for name, parameter in inspect.signature(function).parameters.items()
            if parameter.default is not inspect.Parameter.empty}


# A recipe's defaults are GG-CNN's: those of the training loop and of the dataset, read from them.
_TRAINING = _defaults(train)
_STREAM = _defaults(RcStreamDataset.__init__)

# rc_visard's "Medium" depth mode: 320 x 240, half the focal length of the 640 x 480 mode, and
# SGM over 8 paths as Hirschmueller's (the paper's [13]; the library's default is 5, chosen for
# speed): trained and scored on 8-path depth, make run's command gave 57.0 % held-out against
# 51.5 % with 5 paths, and GG-CNN 50.0 % against 46.5 % (docs/training.md).
MEDIUM_INTRINSICS = {'width': 320, 'height': 240, 'focal_px': 271.5, 'cx': 159.5, 'cy': 119.5}
MEDIUM_MODE = {**MEDIUM_INTRINSICS, 'sgm': {'num_disparities': 64, 'paths': 8}}
# The annotator's default pruning tiles, which the paper's data and every held-out set use.
PAPER_TILES = (16, 12)


@dataclass(frozen=True)
class Recipe:
    name: str
    lr: float = _TRAINING['lr']
    batch_size: int = 8
    # Loss weight of a labelled pixel against a background one (GGCNN.compute_loss); 1 = GG-CNN.
    positive_weight: float = _TRAINING['positive_weight']
    # Loss weight of the width term (GGCNN.compute_loss); 1 = GG-CNN.
    width_weight: float = _TRAINING['width_weight']
    # Share the labelled pixels' extra weight out so that every crop's labels weigh the same
    # (GGCNN.compute_loss balance_crops); False = per pixel, as GG-CNN.
    balance_crops: bool = _TRAINING['balance_crops']
    # Train on each crop under a random one of the square's eight symmetries
    # (torch_data.augment); the paper trains without augmentation.
    augment: bool = _TRAINING['augment']
    # Adam's learning rate over the run: 'constant' (GG-CNN) or 'cosine' (down to zero).
    lr_schedule: str = _TRAINING['lr_schedule']
    crop: int = _STREAM['crop']
    sensor_mode: dict = field(default_factory=dict)
    tiles: tuple = PAPER_TILES
    # Draw each training sample's target maps best rectangle last (RcStreamDataset best_last).
    best_last: bool = _STREAM['best_last']
    # The training maps' quality (pos) by the rectangle's rank in the annotator's score: 1 for
    # the best, this for the worst (RcStreamDataset quality_floor); 1.0 = GG-CNN's binary map.
    quality_floor: float = _STREAM['quality_floor']
    # The share of training objects that are random objects (unions of random convex pieces,
    # RcStreamDataset sources); the rest are the training families. 0 = families only.
    random_fraction: float = 0.0
    # (min, max) of each training crop's zoom, a change of focal length (RcStreamDataset zoom);
    # (1, 1) = none, as the paper.
    zoom: tuple = _STREAM['zoom']
    # 0: every training item is a fresh sample of the stream; N > 0: N samples are generated
    # once and the training reshuffles them every pass.
    cache: int = 12000
    # The network's six channel counts (encoder, then decoder); GG-CNN's by default.
    filter_sizes: tuple = FILTER_SIZES
    # What the network sees, in training and in every evaluation (RcStreamDataset inputs):
    # 'depth' (GG-CNN, the paper), 'rgb' or 'rgbd' (the colour camera's image, and its
    # registered depth).
    inputs: str = _STREAM['inputs']
    # Every difference from ``paper``, in words, each with what ``paper`` does instead.
    changes: tuple = ()

    def native_config(self, training=True):
        """Native generator config: the sensor mode, plus the recipe's label density for the
        training stream (``training=False``: the paper's density, for held-out sets)."""
        config = {key: (dict(value) if isinstance(value, dict) else value)
                  for key, value in self.sensor_mode.items()}
        tiles = self.tiles if training else PAPER_TILES
        if tiles != PAPER_TILES:
            config['annotation'] = {'tiles_x': tiles[0], 'tiles_y': tiles[1]}
        return config

    def stream_options(self):
        """The keyword arguments of the training ``RcStreamDataset`` this recipe sets."""
        sources = None
        if self.random_fraction > 0:
            sources = {'families': 1.0 - self.random_fraction, 'random': self.random_fraction}
        return {'best_last': self.best_last, 'quality_floor': self.quality_floor,
                'zoom': self.zoom, 'sources': sources, 'inputs': self.inputs}

    def training_options(self):
        """The keyword arguments of ``torch_data.train.train`` this recipe sets."""
        return {'lr': self.lr, 'positive_weight': self.positive_weight,
                'width_weight': self.width_weight, 'balance_crops': self.balance_crops,
                'augment': self.augment,
                'lr_schedule': self.lr_schedule}

    def model(self):
        """A freshly initialised GG-CNN of this recipe's inputs and filter sizes."""
        return GGCNN(input_channels=INPUT_CHANNELS[self.inputs], filter_sizes=self.filter_sizes)

    def with_changes(self, **overrides):
        """This recipe with some fields replaced (e.g. from command-line options)."""
        return replace(self, **overrides)


_PAPER = Recipe('paper')
RECIPES = {
    'paper': _PAPER,
    'paper_medium': _PAPER.with_changes(name='paper_medium', crop=192, sensor_mode=MEDIUM_MODE,
                                        cache=1500),
    'cpu': Recipe(
        'cpu', lr=3e-3, positive_weight=10.0, width_weight=4.0, balance_crops=True, augment=True,
        lr_schedule='cosine', crop=192, sensor_mode=MEDIUM_MODE, tiles=(32, 24),
        best_last=True, quality_floor=0.5, cache=1500, filter_sizes=(32,) * 6,
        changes=(
            "sensor in rc_visard's 320 x 240 Medium depth mode with a 192 px crop (the same "
            "crop rule): a training step costs 0.35x and a sample about 0.5x of 640 x 480 / 300; "
            "its SGM runs 8 paths (the library's default: 5), which trains better (MEDIUM_MODE)",
            "1500 training images generated once and reused (the paper: 12,000)",
            "each training crop under a random one of the square's eight symmetries (GG-CNN's "
            "Cornell loader rotates by k x 90 degrees; the paper trains without augmentation)",
            "labelled pixels weigh 10x in the loss (GG-CNN: 1x), that extra weight shared out "
            "so that every crop's labels weigh the same (GG-CNN: per pixel, so large objects "
            "dominate)",
            "the width term weighs 4x (GG-CNN: 1x): GG-CNN's fixed 150 px divisor was set for "
            "Cornell's 640 x 480 close-ups; the Medium mode halves every length",
            "Adam learning rate 3e-3 (GG-CNN: 1e-3), cosine decay to zero over the run "
            "(GG-CNN: constant)",
            "training labels pruned on 32 x 24 tiles instead of 16 x 12 (held-out labels keep "
            "16 x 12), target maps drawn best rectangle last",
            "the quality target graded by the annotator's score rank, 1 for the best rectangle "
            "down to 0.5 for the worst (GG-CNN: 1 on every rectangle): GG-CNN's evaluation "
            "scores the one highest peak, and the annotator's best grasp is always in the "
            "held-out ground truth",
            "32 channels in every layer (GG-CNN: 32, 16, 8, 8, 16, 32; the same kernels, "
            "strides and heads): 2.5x the parameters at about 1.15x the step time; GG-CNN "
            "underfits these images (benchmarks/training_fit.py --variants, docs/training.md)",
        )),
}
