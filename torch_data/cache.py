"""Loaders for training and evaluation, and a dataset's items generated once and kept in memory
(the cached recipes' training set and every run's held-out set)."""

import copy
import hashlib
import time

import numpy as np
import torch
from torch.utils.data import DataLoader
from tqdm import tqdm

from .folders import collate_grasps
from .targets import TARGET_BACKGROUND, TARGET_MAPS


def make_loader(dataset, batch_size, workers, shuffle=False, seed=0):
    """DataLoader for stream (iterable) or in-memory / folder (map-style) datasets."""
    iterable = isinstance(dataset, torch.utils.data.IterableDataset)
    generator = torch.Generator().manual_seed(seed) if shuffle and not iterable else None
    return DataLoader(dataset, batch_size=batch_size, num_workers=workers,
                      shuffle=shuffle and not iterable, generator=generator,
                      collate_fn=collate_grasps, pin_memory=torch.cuda.is_available(),
                      persistent_workers=workers > 0)


def endless_batches(loader):
    """Endless batches: restarts a finite loader when it runs out."""
    while True:
        empty = True
        for batch in loader:
            empty = False
            yield batch
        if empty:
            raise ValueError("the training dataset yielded no batch")


class CachedSamples(torch.utils.data.Dataset):
    """``count`` items of a dataset, generated once on ``workers`` DataLoader workers and kept
    in memory (each worker's tensors are copied out, so no shared-memory handle stays open).

    Items keep the dataset's GG-CNN fields (x, the four target maps, padded grasps,
    num_grasps, index) and come back bit for bit. The target maps are stored sparsely: off the
    labelled pixels GG-CNN's maps are constants (``targets.TARGET_BACKGROUND``), so only the
    labelled pixels' values are kept (12,000 images of 300 x 300 take 4.4 GB instead of 22;
    a recipe's graded ``pos`` keeps its values there too).
    ``seconds`` is the generation time; ``pool_hash`` a SHA-256 over the items in index order
    (their input, target maps and ground truth), the same on every machine for the same
    dataset and count, since the generator's bytes are: a resumed run checks it.
    """

    KEYS = ('x', 'grasps', 'num_grasps', 'index')

    def __init__(self, dataset, count, workers=2, desc='generating', progress=True):
        if count < 1:
            raise ValueError(f"count must be >= 1, got {count}")
        # A copy of the given length: the caller's dataset keeps its own.
        dataset = copy.copy(dataset)
        dataset.length = count
        items, digests = [], {}
        started = time.perf_counter()
        loader = DataLoader(dataset, batch_size=None, num_workers=workers)
        for item in tqdm(loader, total=len(dataset), desc=desc, unit='sample',
                         disable=not progress, leave=False):
            items.append(self._pack(item))
            digests[int(item['index'])] = self.item_digest(item)
        self.items = items
        self.seconds = time.perf_counter() - started
        pool = hashlib.sha256()
        for index in sorted(digests):
            pool.update(digests[index])
        self.pool_hash = pool.hexdigest()

    @staticmethod
    def item_digest(item):
        """SHA-256 of one item's index, input, target maps and ground truth."""
        digest = hashlib.sha256()
        for key in ('index', 'x') + TARGET_MAPS + ('grasps', 'num_grasps'):
            digest.update(item[key].numpy().tobytes())
        return digest.digest()

    @classmethod
    def _pack(cls, item):
        packed = {key: item[key].clone() for key in cls.KEYS}
        labelled = item['pos'].flatten() > 0
        background = all((item[key].flatten()[~labelled] == TARGET_BACKGROUND[key]).all()
                         for key in TARGET_MAPS)
        if not (background and (item['pos'].flatten()[labelled] <= 1).all()):
            raise ValueError("target maps are not GG-CNN's (pos in [0, 1], background " +
                             ", ".join(f"{key} {value:g}" for key, value in TARGET_BACKGROUND.items()) +
                             ")")
        packed['labelled'] = labelled.nonzero().flatten().to(torch.int32)
        packed['targets'] = torch.stack([item[key].flatten()[labelled]
                                         for key in TARGET_MAPS])
        packed['shape'] = tuple(item['pos'].shape)
        return packed

    def __len__(self):
        return len(self.items)

    def __getitem__(self, index):
        packed = self.items[index]
        item = {key: packed[key] for key in self.KEYS}
        labelled = packed['labelled'].long()
        for row, key in enumerate(TARGET_MAPS):
            flat = torch.full((int(np.prod(packed['shape'])),), TARGET_BACKGROUND[key],
                              dtype=torch.float32)
            flat[labelled] = packed['targets'][row]
            item[key] = flat.view(packed['shape'])
        return item
