"""Console commands of `pip install .` (pyproject.toml [project.scripts]).

Each is its `python -m` form: the same main(), the same arguments and --help. The wrappers only
make the exit status 0 on success (a console script exits with what its function returns, and
these mains return their results).

    sgmgrasp-train          python -m torch_data.train
    sgmgrasp-export         python -m torch_data.export
    sgmgrasp-preview        python -m sgmgrasp.preview          (sgmgrasp.preview:main itself)
    sgmgrasp-iou-benchmark  python -m torch_data.iou_benchmark   (benchmarks/iou_benchmark.py)
    sgmgrasp-evaluate       python -m torch_data.evaluate
"""


def train(argv=None):
    from .train import main
    main(argv)
    return 0


def export(argv=None):
    from .export import main
    main(argv)
    return 0


def iou_benchmark(argv=None):
    from .iou_benchmark import main
    main(argv)
    return 0


def evaluate(argv=None):
    from .evaluate import main
    main(argv)
    return 0
