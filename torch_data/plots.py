"""The pictures of a training run: its curves and its held-out predictions."""

import numpy as np

from .evaluation import PEAK_THRESHOLD


def save_curves(history, path, title=''):
    """PNG: training loss, held-out IoU success and the quality-map maxima against steps."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure, (loss_axis, iou_axis, q_axis) = plt.subplots(1, 3, figsize=(14, 4))
    steps = [entry['steps'] for entry in history]
    loss_axis.plot(steps, [entry['loss'] for entry in history], marker='o')
    loss_axis.set(xlabel='training step', ylabel='mean training loss', yscale='log',
                  title='GG-CNN loss')
    iou_axis.plot(steps, [100 * entry['iou_success'] for entry in history], marker='o')
    iou_axis.set(xlabel='training step', ylabel='IoU success [%]', ylim=(0, 100),
                 title=f"held-out IoU success ({history[-1]['total']} samples)")
    q_axis.plot(steps, [entry['q_max_positive'] for entry in history], marker='o',
                label='on labelled pixels')
    q_axis.plot(steps, [entry['q_max_elsewhere'] for entry in history], marker='o',
                label='elsewhere')
    q_axis.axhline(PEAK_THRESHOLD, color='grey', ls='--', label='detection threshold')
    q_axis.set(xlabel='training step', ylabel='median of the per-crop maximum',
               title='held-out quality map')
    q_axis.legend()
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _outline(ax, rect, colour, width):
    corners = np.vstack([rect, rect[:1]])
    ax.plot(corners[:, 1], corners[:, 0], color=colour, lw=width)


def save_predictions(samples, path, columns=6):
    """PNG of held-out crops: depth with ground truth (green) and the detected grasp (red,
    its opening edges thick), and the network's smoothed quality map below each."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    columns = min(columns, len(samples))
    rows = 2 * ((len(samples) + columns - 1) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(2.6 * columns, 2.6 * rows),
                                squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for k, sample in enumerate(samples):
        top, bottom = axes[2 * (k // columns)][k % columns], axes[2 * (k // columns) + 1][k % columns]
        x = np.ma.masked_where(sample['x'] == 0, sample['x'])
        top.imshow(x, cmap='gray')
        top.set_facecolor('black')
        for rect in sample['grasps']:
            _outline(top, rect, 'lime', 0.8)
        for rect in sample['detected']:
            _outline(top, rect, 'red', 1.0)
            top.plot(rect[:2, 1], rect[:2, 0], color='red', lw=2.5)
            top.plot(rect[2:, 1], rect[2:, 0], color='red', lw=2.5)
        verdict = 'correct' if sample['success'] else ('wrong' if sample['detected']
                                                        else 'no detection')
        top.set_title(verdict, fontsize=8, color='green' if sample['success'] else 'red')
        image = bottom.imshow(sample['quality'], cmap='magma', vmin=0, vmax=1)
        bottom.set_title(f"quality, max {sample['quality'].max():.2f}", fontsize=8)
    figure.colorbar(image, ax=axes.ravel().tolist(), shrink=0.5, label='grasp quality')
    figure.suptitle('held-out predictions: green ground truth, red detection '
                    '(thick: opening edges)')
    figure.savefig(path, dpi=90)
    plt.close(figure)
