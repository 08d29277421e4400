"""Label statistics of the stream as GG-CNN's loader sees them, beside Cornell's.

For each training recipe (``torch_data.recipes``: the paper's and the CPU one) it generates
training samples and reports, over the crop GG-CNN trains on (300 px of 640 x 480 for the paper,
192 px of 320 x 240 for the CPU recipe): the fraction of
positive pixels (``pos > 0``), rectangles per object, the object's size in pixels (mask area in
the full image, and the side of a square of that area), rectangle length (opening) and width
(jaw) in pixels, and the fraction of depth holes in the crop. Medians with the 10th and 90th
percentiles.

    .venv/bin/python benchmarks/label_statistics.py --samples 200

Cornell, for comparison (sources in docs/labels.md, "Statistics against Cornell"): 885 images of 240 objects, one
object per image, 5,110 positive rectangles (5.8 per image), depth inpainted (no holes).
"""

import argparse

import numpy as np
import torch
from tqdm import tqdm

from torch_data.dataset import RcStreamDataset
from torch_data.recipes import RECIPES
from torch_data.targets import rectangle_length, rectangle_width


def statistics(dataset, count, workers):
    dataset.length = count
    rows = {'positive pixels [%]': [], 'rectangles per object': [], 'object area [px]': [],
            'object side [px]': [], 'rectangle length [px]': [], 'rectangle width [px]': [],
            'depth holes in crop [%]': []}
    loader = torch.utils.data.DataLoader(dataset, batch_size=None, num_workers=workers)
    for item in tqdm(loader, total=count, desc=dataset.recipe_name, leave=False):
        rows['positive pixels [%]'].append(100 * float((item['pos'] > 0).float().mean()))
        rows['depth holes in crop [%]'].append(100 * float((item['x'] == 0).float().mean()))
        objects = int(item['num_objects'])
        rows['rectangles per object'].append(int(item['num_grasps']) / max(objects, 1))
        mask = item['mask'].numpy()
        for instance in range(1, objects + 1):
            area = int((mask == instance).sum())
            rows['object area [px]'].append(area)
            rows['object side [px]'].append(area ** 0.5)
        for rect in item['grasps'][:int(item['num_grasps'])].numpy().astype(np.float64):
            rows['rectangle length [px]'].append(rectangle_length(rect))
            rows['rectangle width [px]'].append(rectangle_width(rect))
    return {name: np.percentile(values, [10, 50, 90]) if values else np.full(3, np.nan)
            for name, values in rows.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--samples', type=int, default=200)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--recipes', nargs='+', default=sorted(RECIPES), choices=sorted(RECIPES))
    args = parser.parse_args(argv)
    tables = {}
    for name in args.recipes:
        recipe = RECIPES[name]
        dataset = RcStreamDataset(0, split='train', output='full', max_grasps=128,
                                  crop=recipe.crop, **recipe.stream_options(),
                                  config=recipe.native_config())
        dataset.recipe_name = name
        tables[name] = statistics(dataset, args.samples, args.workers)
    names = list(next(iter(tables.values())))
    print(f"{args.samples} training samples per recipe; median [p10, p90]")
    print(f"| quantity | " + " | ".join(tables) + " |")
    print("|---|" + "---|" * len(tables))
    for quantity in names:
        cells = [f"{t[quantity][1]:.3g} [{t[quantity][0]:.3g}, {t[quantity][2]:.3g}]"
                 for t in tables.values()]
        print(f"| {quantity} | " + " | ".join(cells) + " |")
    return tables


if __name__ == '__main__':
    main()
