"""Console commands of `pip install .` (pyproject.toml [project.scripts]).

Each is its `python -m` form: the same main(), the same arguments and --help. The wrappers only
make the exit status 0 on success (a console script exits with what its function returns, and
these mains return their results).

    sgmgrasp-train          python -m torch_data.train
    sgmgrasp-export         python -m torch_data.export
    sgmgrasp-preview        python -m sgmgrasp.preview          (sgmgrasp.preview:main itself)
    sgmgrasp-iou-benchmark  python benchmarks/iou_benchmark.py
"""
import importlib.util
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def train(argv=None):
    from .train import main
    main(argv)
    return 0


def export(argv=None):
    from .export import main
    main(argv)
    return 0


def iou_benchmark_path():
    """benchmarks/iou_benchmark.py: the copy a wheel carries (setup.py's build_py), or the
    source tree's (an editable install or a clone)."""
    for path in (os.path.join(HERE, '_benchmarks', 'benchmarks', 'iou_benchmark.py'),
                 os.path.join(os.path.dirname(HERE), 'benchmarks', 'iou_benchmark.py')):
        if os.path.isfile(path):
            return path
    raise SystemExit('sgmgrasp-iou-benchmark: benchmarks/iou_benchmark.py is not installed '
                     f'(looked beside {HERE})')


def load_iou_benchmark():
    """The benchmark script as a module. It puts its ../pybind and .. in front of sys.path at
    import (for `python benchmarks/iou_benchmark.py` in a clone); that is undone once it has
    imported torch_data, so the installed packages are the ones used and nothing else leaks."""
    # The benchmark's own imports, loaded before its sys.path entries exist.
    for name in ('torch', 'torch_data.dataset', 'torch_data.folders', 'torch_data.models',
                 'torch_data.recipes', 'torch_data.train'):
        importlib.import_module(name)
    path = iou_benchmark_path()
    spec = importlib.util.spec_from_file_location('torch_data._iou_benchmark', path)
    module = importlib.util.module_from_spec(spec)
    saved = list(sys.path)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(spec.name, None)
        raise
    finally:
        sys.path[:] = saved
    return module


def iou_benchmark(argv=None):
    # TODO(iou_benchmark move): once the benchmark's logic lives in torch_data/iou_benchmark.py,
    # point the entry point at torch_data.iou_benchmark:main and drop this loader and the copy.
    load_iou_benchmark().main(argv)
    return 0
