"""Run by test_distributed.py under ``torchrun --nproc_per_node 2``: every rank streams its
share of a small RcStreamDataset through a 2-worker DataLoader; rank 0 writes what all ranks
saw (index -> checksum of the sample) as JSON to argv[1]."""

import json
import sys

import torch
import torch.distributed as dist
from torch.utils.data import DataLoader

from torch_data.dataset import RcStreamDataset

from conftest import TINY_CONFIG  # this script's folder is on sys.path

LENGTH = 10


def checksum(item):
    return float(item['x'].double().sum() + item['pos'].double().sum()
                 + item['grasps'].double().sum())


def main(out_path):
    dist.init_process_group('gloo')
    dataset = RcStreamDataset(3, length=LENGTH, crop=96, config=TINY_CONFIG)
    loader = DataLoader(dataset, batch_size=None, num_workers=2)
    seen = [(int(item['index']), checksum(item)) for item in loader]
    gathered = [None] * dist.get_world_size()
    dist.all_gather_object(gathered, {'rank': dist.get_rank(), 'len': len(dataset),
                                      'seen': seen})
    if dist.get_rank() == 0:
        with open(out_path, 'w') as handle:
            json.dump(gathered, handle)
    dist.destroy_process_group()


if __name__ == '__main__':
    torch.set_num_threads(1)
    main(sys.argv[1])
