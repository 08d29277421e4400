"""benchmarks/bench_dataloader.py's native batch holds the same work as the loader: every attempt
the dataset makes for an item, its regenerations of scenes without grasps included."""
import sgmgrasp
from conftest import TINY_CONFIG as SMALL, load_benchmark
from torch_data.dataset import RcStreamDataset


def test_attempt_seeds_are_the_datasets_own_attempts():
    script = load_benchmark('bench_dataloader')
    dataset = RcStreamDataset(0, crop=96, config=SMALL)
    regenerated = 0
    with sgmgrasp.Generator(dataset.native_config) as generator:
        for index in range(16):
            seeds = script.attempt_seeds(dataset, generator, index, 1)
            sample, seed = dataset.native_sample(index)
            assert seeds[-1] == seed, f"item {index}"
            assert len(sample.grasps) > 0
            for failed in seeds[:-1]:   # the attempts before were scenes without grasps
                assert len(generator.generate(failed).grasps) == 0
            regenerated += len(seeds) > 1
        # Consecutive items give consecutive runs of attempts.
        assert script.attempt_seeds(dataset, generator, 3, 2) == (
            script.attempt_seeds(dataset, generator, 3, 1) + script.attempt_seeds(dataset, generator, 4, 1))
    assert regenerated > 0, "no item here was regenerated: the check needs one"
