"""``RcStreamDataset``: an endless (or fixed-length) stream of generated rc_visard SGM samples.

Seeds. Sample ``i`` of a dataset is generated natively from
``sample_seed(seed, split, i, epoch, attempt)`` (``torch_data.splits``, which documents the hash):
the split puts test samples in a seed space disjoint from training, and the two splits also draw
from disjoint object families (``family_mask``, ``family_split``). ``epoch`` is 0 for
fixed-length datasets (a fixed train or validation set stays fixed) and the ``set_epoch`` value
for endless streams. ``attempt`` counts regenerations of a scene without any grasp (see
``require_grasps``).

Sharding (see ``torch_data.sharding``): indices are split strided over
``rank x DataLoader worker``. Results depend only on (seed, split, index, epoch), never on the
number of workers or ranks.

Supported DataLoader use: leave ``shuffle``/``sampler`` unset (DataLoader rejects them for
iterable datasets); ``worker_init_fn`` is not needed; fork, spawn and forkserver all work
because the dataset holds only plain data and creates its native Generator (threads=1) lazily in
each worker. ``set_epoch`` changes an endless stream's seeds; with ``persistent_workers=True`` it
cannot reach worker copies, so keep one long-lived iterator over an endless stream instead.
"""

import copy
import itertools

import torch
from torch.utils.data import IterableDataset

from .sharding import (distributed_rank_world, shard_indices, shard_info, shard_length,
                       worker_role)
from .sources import mesh_folders, parse_sources, sources_config
from .items import (CROP_MODES, INPUT_CHANNELS, INPUTS, MAX_ZOOM, check_zoom, convert,  # noqa: F401
                    rectangles_from_grasps)
from .splits import SPLIT_TAGS, UINT64_MAX, family_split, sample_seed
from .targets import check_quality_floor

OUTPUTS = ('ggcnn', 'full')
DEFAULT_SENSOR = 'rc_visard65'
# Regenerations allowed for a scene without any grasp before the empty sample is kept.
MAX_ATTEMPTS = 8


class RcStreamDataset(IterableDataset):
    """Generated rc_visard SGM depth + Cornell-style grasp rectangles, for GG-CNN.

    Args:
        seed: base seed (uint64) of the stream.
        sensor: one of ``sgmgrasp.SENSORS``.
        objects: (min, max) objects per scene.
        length: number of samples, or None for an endless stream.
        crop: side of the square network input in pixels.
        crop_mode: 'center' = GG-CNN's Cornell crop centred on the mean ground-truth corner
            (uses the labels, as GG-CNN does also at evaluation); 'objects' = centred on the
            object pixels of the mask (no labels); 'random' = uniform position from the sample
            seed. Windows are shifted to lie inside the image; a scene without grasps (or
            objects) is cropped at the image centre.
        output: 'ggcnn' (network input, targets, padded ground truth) or 'full' (also the
            full-resolution left/right images, raw and ground-truth depth, disparity, mask,
            intrinsics, camera pose and object families/poses).
        split: 'train' (training families, training seeds) or 'test' (held-out families,
            disjoint seeds).
        test_families: held-out family ids; default ``family_split(0)[1]``.
        bin: render the scene in a load carrier.
        views_per_scene: passed to the native generator.
        max_grasps: ground-truth rectangles kept in ``grasps`` (the first ones in the binding's
            order); the target maps are always drawn from all of them.
        require_grasps: regenerate (next ``attempt`` seed) a scene without grasps, up to
            MAX_ATTEMPTS times. The views it discards are neither shaded nor matched (the
            library's ``skip_views_without_grasps``); the items are the same bytes either way.
        best_last: draw the target maps from the worst-scoring rectangle to the best. GG-CNN
            draws in file order and later rectangles overwrite earlier ones; the binding lists
            the best first, so by default (False, the paper's recipe) where compact regions
            overlap, around an object's centre, the worse grasps set the angle and width
            targets. The ground truth in ``grasps`` is the same either way.
        quality_floor: the ``pos`` target of each rectangle by its rank in the annotator's
            score (``targets.ranked_quality``): 1 for the best, ``quality_floor`` for the worst.
            1.0 (the paper's recipe) is GG-CNN's map, 1 on every rectangle.
        zoom: (min, max) of a per-item zoom factor, drawn log-uniformly from the sample seed:
            the crop window's side is ``crop / zoom`` (at most the image's smaller side, which
            bounds the zoom out), resampled to ``crop`` by nearest neighbour (so unmatched
            zeros stay zeros) with the rectangles scaled alike. A zoom is a change of focal
            length: objects look smaller or larger at the same depth relief. (1, 1), the
            paper's protocol, crops without resampling.
        sources: None (the split's families only) or weights per object over 'families',
            'random' (random objects, training only) and 'meshes' (``torch_data.sources``).
        mesh_dirs: a folder or a list of folders of mesh files, for ``sources['meshes']``.
        inputs: what ``x`` holds: 'depth' (GG-CNN's input), 'rgb' (the colour camera's image)
            or 'rgbd' (both, depth first, GG-CNN's RGB-D order). With the colour image the
            native colour camera is on and the item is the colour camera's: the depth
            registered to it (``depth_registered``), the rectangles moved into its image
            (``items.ColourFrame``; the identity for an rc_visard, whose colour camera is its
            left camera), the crop window cut from it.
        config: extra native configuration keys (e.g. width/height).

    Each item is a dict of tensors: ``x`` (C, crop, crop), C = ``INPUT_CHANNELS[inputs]``: the
    normalised depth (valid pixels minus their mean) and/or the colour image (scaled to [0, 1]
    minus its mean, GG-CNN's ``Image.normalise``); ``pos``, ``cos``,
    ``sin``, ``width`` (1, crop, crop) GG-CNN targets; ``grasps`` (max_grasps, 4, 2) corners
    (row, col) in crop pixels, zero padded, with ``num_grasps`` valid; ``index``; ``crop_offset``
    (top, left) of the crop in the image.
    """

    def __init__(self, seed=0, *, sensor=DEFAULT_SENSOR, objects=(1, 1), length=None, crop=300,
                 crop_mode='center', output='ggcnn', split='train', test_families=None,
                 bin=False, views_per_scene=1, max_grasps=64, require_grasps=True,
                 best_last=False, quality_floor=1.0, zoom=(1.0, 1.0), sources=None, mesh_dirs=None,
                 inputs='depth', config=None):
        super().__init__()
        if not 0 <= int(seed) <= UINT64_MAX:
            raise ValueError(f"seed must lie in [0, 2**64), got {seed}")
        if split not in SPLIT_TAGS:
            raise ValueError(f"split must be one of {sorted(SPLIT_TAGS)}, got {split!r}")
        if crop_mode not in CROP_MODES:
            raise ValueError(f"crop_mode must be one of {CROP_MODES}, got {crop_mode!r}")
        if output not in OUTPUTS:
            raise ValueError(f"output must be one of {OUTPUTS}, got {output!r}")
        if inputs not in INPUTS:
            raise ValueError(f"inputs must be one of {INPUTS}, got {inputs!r}")
        min_objects, max_objects = (int(n) for n in objects)
        if not 1 <= min_objects <= max_objects:
            raise ValueError(f"objects must be (min, max) with 1 <= min <= max, got {objects}")
        if length is not None and int(length) < 0:
            raise ValueError(f"length must be None or >= 0, got {length}")
        if int(crop) < 1:
            raise ValueError(f"crop must be >= 1, got {crop}")
        if int(max_grasps) < 1:
            raise ValueError(f"max_grasps must be >= 1, got {max_grasps}")
        quality_floor = check_quality_floor(quality_floor, 'quality_floor')
        zoom = check_zoom(zoom)
        if test_families is None:
            test_families = family_split(0)[1]
        test_families = sorted({int(f) for f in test_families})
        import sgmgrasp
        if not test_families or not all(0 <= f < sgmgrasp.SHAPE_FAMILY_COUNT for f in test_families):
            raise ValueError(f"test_families must be non-empty shape family ids in [0, "
                             f"{sgmgrasp.SHAPE_FAMILY_COUNT}), got {test_families}")
        families = test_families if split == 'test' else \
            [f for f in range(sgmgrasp.SHAPE_FAMILY_COUNT) if f not in test_families]
        if not families:
            raise ValueError("test_families leaves no training family")
        self.sources = parse_sources(sources, split)
        self.mesh_dirs = tuple(mesh_folders(mesh_dirs))
        native_sources = sources_config(self.sources, self.mesh_dirs)

        self.seed = int(seed)
        self.sensor = sensor
        self.objects = (min_objects, max_objects)
        self.length = None if length is None else int(length)
        self.crop = int(crop)
        self.crop_mode = crop_mode
        self.output = output
        self.split = split
        self.test_families = tuple(test_families)
        self.families = tuple(families)
        self.bin = bool(bin)
        self.views_per_scene = int(views_per_scene)
        self.max_grasps = int(max_grasps)
        self.require_grasps = bool(require_grasps)
        self.best_last = bool(best_last)
        self.quality_floor = quality_floor
        self.zoom = zoom
        self.inputs = inputs
        self.native_config = dict(config or {})
        if inputs != 'depth':
            self.native_config['colour'] = {**self.native_config.get('colour', {}), 'enabled': 1}
        self.native_config.update({
            'sensor': sensor, 'min_objects': min_objects, 'max_objects': max_objects,
            'family_mask': sum(1 << f for f in families), 'use_bin': int(self.bin),
            'views_per_scene': self.views_per_scene, 'threads': 1, **native_sources,
        })
        if self.require_grasps and self.native_config.get('annotate', 1):
            self.native_config['skip_views_without_grasps'] = 1
        self.epoch = 0
        self._generator = None
        self._inherited_rank_world = None
        self._resume_point = (0, 1)

    # -- pickling: never ship the native handle; remember the parent's process group ----------
    def __getstate__(self):
        state = dict(self.__dict__)
        state['_generator'] = None
        if torch.distributed.is_available() and torch.distributed.is_initialized():
            state['_inherited_rank_world'] = (torch.distributed.get_rank(),
                                              torch.distributed.get_world_size())
        return state

    def close(self):
        """Release the native generator of this copy (recreated on the next use)."""
        generator = getattr(self, '_generator', None)
        self._generator = None
        if generator is not None:
            generator.close()

    def set_epoch(self, epoch):
        """Select the seeds of an endless stream's epoch (no effect on fixed-length datasets)."""
        if int(epoch) < 0:
            raise ValueError(f"epoch must be >= 0, got {epoch}")
        self.epoch = int(epoch)

    def __len__(self):
        """Samples this rank yields (over all its workers); endless streams have no length."""
        if self.length is None:
            raise TypeError("an endless RcStreamDataset (length=None) has no len()")
        rank, world = distributed_rank_world(self._inherited_rank_world)
        return shard_length(self.length, rank, world)

    def __iter__(self):
        batches, batch_size = self._resume_point
        # The original loader's worker whose shard this one continues (see resumed_at).
        role, num_workers = worker_role(batches)
        global_id, num_shards = shard_info(self._inherited_rank_world, batches)
        skipped = len(range(role, batches, num_workers)) * batch_size
        for index in itertools.islice(shard_indices(global_id, num_shards, self.length),
                                      skipped, None):
            yield self.get(index)

    def resumed_at(self, batches, batch_size):
        """A copy whose iteration continues a DataLoader of ``batch_size`` over this stream
        after its first ``batches`` batches, for a loader of the same worker count. Such a
        loader takes its batches from its workers in turn (torch's in-order default): worker
        ``w`` of ``W`` made ``len(range(w, batches, W))`` of them, and the next is due from
        worker ``batches % W``. The copy's worker ``w`` therefore continues the shard of the
        original's worker ``(w + batches) % W`` from where it stood."""
        if int(batches) < 0 or int(batch_size) < 1:
            raise ValueError(f"batches must be >= 0 and batch_size >= 1, got {batches}, "
                             f"{batch_size}")
        resumed = copy.copy(self)
        resumed._resume_point = (int(batches), int(batch_size))
        return resumed

    def _native(self):
        if self._generator is None:
            import sgmgrasp
            self._generator = sgmgrasp.Generator(self.native_config)
        return self._generator

    def _matched(self, seed):
        """The sample of ``seed`` shaded and matched whatever its grasps: for the last attempt
        of an item that found none (rare), which the item still needs the depth of."""
        import sgmgrasp
        config = dict(self.native_config, skip_views_without_grasps=0)
        with sgmgrasp.Generator(config) as generator:
            return generator.generate(seed)

    def native_sample(self, index):
        """(binding Sample, its seed) behind item ``index``, before cropping/targets."""
        if index < 0 or (self.length is not None and index >= self.length):
            raise IndexError(f"index {index} out of range for length {self.length}")
        epoch = self.epoch if self.length is None else 0
        for attempt in range(MAX_ATTEMPTS):
            seed = sample_seed(self.seed, self.split, index, epoch, attempt, self.views_per_scene)
            sample = self._native().generate(seed)
            if len(sample.grasps) > 0 or not self.require_grasps:
                break
        else:
            if self.native_config.get('skip_views_without_grasps'):
                sample = self._matched(seed)
        return sample, seed

    def get(self, index):
        """Sample ``index`` of this dataset (deterministic; what iteration yields for it)."""
        return self.get_with_sample(index)[0]

    def get_with_sample(self, index):
        """(item ``index``, the binding Sample behind it): for measures that need the scene."""
        sample, seed = self.native_sample(index)
        return convert(self, sample, index, seed), sample

    def __repr__(self):
        lines = [f"{type(self).__name__}(",
                 f"    seed={self.seed}, split={self.split!r}, length={self.length},",
                 f"    sensor={self.sensor!r}, objects={self.objects}, bin={self.bin}, "
                 f"views_per_scene={self.views_per_scene},",
                 f"    crop={self.crop}, crop_mode={self.crop_mode!r}, output={self.output!r}, "
                 f"max_grasps={self.max_grasps}, best_last={self.best_last}, "
                 f"quality_floor={self.quality_floor}, zoom={self.zoom}"
                 f"{f', inputs={self.inputs!r}' if self.inputs != 'depth' else ''},",
                 f"    test_families={list(self.test_families)},"]
        if self.sources is not None:
            lines.append(f"    sources={self.sources}, mesh_dirs={list(self.mesh_dirs)},")
        extra = {k: v for k, v in self.native_config.items()
                 if k not in ('sensor', 'min_objects', 'max_objects', 'family_mask', 'use_bin',
                              'views_per_scene', 'threads', 'object_source', 'mesh_dir')
                 and not k.startswith('source_weight_')}
        if extra:
            lines.append(f"    config={extra},")
        lines.append(")")
        return "\n".join(lines)
