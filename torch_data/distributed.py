"""torch.distributed for training under ``torchrun``: the process group, and the few
collectives the training loop needs (it has no distribution of its own).

``torchrun --nproc_per_node N -m torch_data.train ...`` sets RANK, WORLD_SIZE and LOCAL_RANK;
``init_from_environment`` then joins the group (gloo on CPU, nccl on CUDA, one GPU per local
rank). A plain ``python -m torch_data.train`` is world size 1 and touches no process group.
"""

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Placement:
    """Where this process trains: its rank, the world size and its device."""
    rank: int = 0
    world_size: int = 1
    device: str = 'cpu'

    @property
    def is_main(self):
        """Rank 0, the one process that writes checkpoints, plots and results."""
        return self.rank == 0

    @property
    def distributed(self):
        return self.world_size > 1


def init_from_environment(device=None):
    """The Placement of this process; joins the process group when torchrun started it."""
    world = int(os.environ.get('WORLD_SIZE', '1'))
    cuda = torch.cuda.is_available() and (device is None or str(device).startswith('cuda'))
    if world <= 1:
        return Placement(device=device or ('cuda' if cuda else 'cpu'))
    local_rank = int(os.environ.get('LOCAL_RANK', '0'))
    if cuda:
        torch.cuda.set_device(local_rank)
        device = f'cuda:{local_rank}'
    if not dist.is_initialized():
        dist.init_process_group('nccl' if cuda else 'gloo')
    return Placement(dist.get_rank(), dist.get_world_size(), device or 'cpu')


def shutdown():
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()


def any_rank(flag, placement):
    """True on every rank when ``flag`` is true on some rank (a stop request, say)."""
    if not placement.distributed:
        return bool(flag)
    value = torch.tensor([1 if flag else 0], dtype=torch.int64)
    dist.all_reduce(value, op=dist.ReduceOp.MAX)
    return bool(value.item())


def gather_objects(value, placement):
    """[value of rank 0, value of rank 1, ...] on every rank."""
    if not placement.distributed:
        return [value]
    gathered = [None] * placement.world_size
    dist.all_gather_object(gathered, value)
    return gathered
