"""Which share of a sample stream this process/worker produces (rank x DataLoader worker).

Modelled on webdataset's ``pytorch_worker_info`` and torchdata's ``ShardingFilter``, but
rank-minor: ``global_id = worker_id * world_size + rank`` and ``num_shards = world_size *
num_workers``. Shards are **strided**: shard ``g`` produces sample indices ``g, g + num_shards,
g + 2 * num_shards, ...``, so the shards partition the index range (no index twice, none
skipped). Rank ``r`` therefore gets exactly the indices ``i % world_size == r``, so the ranks'
counts differ by at most one whatever the worker count (``ShardingFilter``'s rank-major id would
give rank 0 up to ``num_workers - 1`` more), and a DataLoader that round-robins its workers with
batch_size=1 yields a rank's indices in increasing order.
"""

import itertools
import os

import torch.distributed as dist
from torch.utils.data import get_worker_info


def distributed_rank_world(inherited=None):
    """(rank, world_size): torch.distributed if initialised here, else ``inherited`` (what the
    parent process saw when it pickled the dataset for spawned workers, where the process group
    does not exist), else the RANK/WORLD_SIZE variables torchrun sets, else (0, 1)."""
    if dist.is_available() and dist.is_initialized():
        return dist.get_rank(), dist.get_world_size()
    if inherited is not None:
        return inherited
    if 'RANK' in os.environ and 'WORLD_SIZE' in os.environ:
        rank, world = int(os.environ['RANK']), int(os.environ['WORLD_SIZE'])
        if not 0 <= rank < world:
            raise ValueError(f"RANK={rank} must lie in [0, WORLD_SIZE={world})")
        return rank, world
    return 0, 1


def worker_id_count():
    """(worker id, number of workers) of the current DataLoader worker, (0, 1) outside one."""
    info = get_worker_info()
    return (info.id, info.num_workers) if info is not None else (0, 1)


def worker_role(rotation=0):
    """(role, number of workers): the worker whose shard the calling worker produces. Its own
    without ``rotation``; with ``rotation`` k, worker ``w`` takes the role of worker
    ``(w + k) % num_workers`` (a resumed loader whose first batch is due from another worker
    than worker 0)."""
    worker, num_workers = worker_id_count()
    return (worker + rotation) % num_workers, num_workers


def shard_info(inherited=None, rotation=0):
    """(global shard id, number of shards) of the calling process/worker, in the role
    ``worker_role(rotation)`` gives it."""
    rank, world = distributed_rank_world(inherited)
    role, num_workers = worker_role(rotation)
    return role * world + rank, world * num_workers


def shard_indices(global_id, num_shards, length=None):
    """Indices of one strided shard of ``range(length)`` (an endless count if length is None)."""
    if not 0 <= global_id < num_shards:
        raise ValueError(f"global_id={global_id} must lie in [0, num_shards={num_shards})")
    if length is None:
        return itertools.count(global_id, num_shards)
    return range(global_id, length, num_shards)


def shard_length(length, global_id, num_shards):
    """How many indices ``shard_indices(global_id, num_shards, length)`` yields."""
    return len(range(global_id, length, num_shards))
