"""The paper's IoU protocol (Table II) and cross-evaluation (Table III): a thin script over
``torch_data.iou_benchmark`` (its docstring and ``--help`` describe the options).

    .venv/bin/python benchmarks/iou_benchmark.py          # CPU size, about 1 h on 2 cores
    .venv/bin/python benchmarks/iou_benchmark.py --full   # the paper's schedule (GPU)
"""

from torch_data.iou_benchmark import main

if __name__ == '__main__':
    main()
