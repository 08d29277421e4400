"""The order in which a run reads an in-memory training set: a pure function of the seed,
the rank and the step, so that a resumed run reads exactly what the uninterrupted one would.

The items a rank holds are read as one endless sequence of passes, pass ``p`` being the
permutation ``randperm(n)`` drawn from a generator seeded with
``hash64(b'sgmgrasp.order', seed, rank, p)``; step ``s`` takes the ``batch_size`` positions
from ``s * batch_size`` on. Every batch is full and no item repeats within a pass; a batch that
straddles two passes takes the end of one and the start of the next (a pass of 1500 items and
batches of 8 ends on a batch of four from each pass).
"""

from torch import Generator, randperm
from torch.utils.data import Sampler

from .splits import hash64


class StepBatchSampler(Sampler):
    """Endless batches of indices into ``count`` items, from step ``start_step`` on."""

    def __init__(self, count, batch_size, seed=0, rank=0, start_step=0):
        if count < 1 or batch_size < 1 or start_step < 0:
            raise ValueError(f"count and batch_size must be >= 1 and start_step >= 0, got "
                             f"{count}, {batch_size}, {start_step}")
        self.count, self.batch_size = int(count), int(batch_size)
        self.seed, self.rank, self.start_step = int(seed), int(rank), int(start_step)

    def permutation(self, pass_index):
        generator = Generator().manual_seed(
            hash64(b'sgmgrasp.order', self.seed, self.rank, pass_index) & (2 ** 63 - 1))
        return randperm(self.count, generator=generator).tolist()

    def batch(self, step, cached=None):
        """The indices of step ``step``'s batch (``cached``: a dict of permutations to reuse)."""
        cached = {} if cached is None else cached
        first = step * self.batch_size
        indices = []
        for position in range(first, first + self.batch_size):
            pass_index, offset = divmod(position, self.count)
            if pass_index not in cached:
                if len(cached) > 1:     # a batch spans at most two passes of count >= batch
                    cached.clear()
                cached[pass_index] = self.permutation(pass_index)
            indices.append(cached[pass_index][offset])
        return indices

    def __iter__(self):
        cached, step = {}, self.start_step
        while True:
            yield self.batch(step, cached)
            step += 1
