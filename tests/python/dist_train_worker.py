"""Run by test_distributed.py under ``torchrun --nproc_per_node 2``: trains GG-CNN with
``torch_data.training.train`` under DistributedDataParallel on synthetic samples, each rank on
its strided share, and rank 0 writes to argv[1] as JSON every rank's final parameters, the
sample indices each rank read at each step, the held-out figures of the sharded evaluation and
those of rank 0 scoring the whole held-out set alone."""

import json
import sys

import torch
from torch.utils.data import DataLoader

from test_train import synthetic_samples
from torch_data.cache import make_loader
from torch_data.distributed import gather_objects, init_from_environment, shutdown
from torch_data.evaluation import evaluate_held_out
from torch_data.folders import collate_grasps
from torch_data.models import GGCNN
from torch_data.order import StepBatchSampler
from torch_data.training import train

SAMPLES, HELD_OUT, STEPS, BATCH = 16, 6, 6, 2


def main(out_path):
    placement = init_from_environment('cpu')
    samples = synthetic_samples(SAMPLES)
    share = samples[placement.rank::placement.world_size]
    held_out = synthetic_samples(HELD_OUT, seed=1)
    seen = []

    def batches(step):
        sampler = StepBatchSampler(len(share), BATCH, seed=0, rank=placement.rank,
                                   start_step=step)
        for batch in DataLoader(share, batch_sampler=sampler, collate_fn=collate_grasps):
            seen.append(batch['index'].tolist())
            yield batch

    torch.manual_seed(0)
    model = GGCNN()
    result = train(model, batches, make_loader(held_out[placement.rank::placement.world_size],
                                               2, 0),
                   epochs=1, batches_per_epoch=STEPS, lr=3e-3, progress=False,
                   placement=placement)
    parameters = torch.cat([p.detach().flatten() for p in model.parameters()]).tolist()
    gathered = gather_objects({'rank': placement.rank, 'parameters': parameters, 'seen': seen},
                              placement)
    if placement.is_main:
        alone = evaluate_held_out(model, make_loader(held_out, 2, 0))
        figures = {key: result['final'][key] for key in ('correct', 'total', 'detected')}
        with open(out_path, 'w') as handle:
            json.dump({'ranks': gathered, 'sharded': figures,
                       'alone': {key: alone[key] for key in figures}}, handle)
    shutdown()


if __name__ == '__main__':
    torch.set_num_threads(1)
    main(sys.argv[1])
