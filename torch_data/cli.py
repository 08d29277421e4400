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

import importlib


def _command(module):
    """The console command of ``torch_data.<module>``: its main(argv), exiting 0. The module is
    imported when the command runs, so that one command does not pay for another's imports."""
    def command(argv=None):
        importlib.import_module(f'.{module}', __package__).main(argv)
        return 0
    command.__name__ = module
    return command


train = _command('train')
export = _command('export')
iou_benchmark = _command('iou_benchmark')
evaluate = _command('evaluate')
