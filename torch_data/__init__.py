"""PyTorch side of sgmgrasp: stream generated SGM depth into GG-CNN training and evaluation.

The native binding (``sgmgrasp``) is imported only when a dataset needs it, so the model,
targets and evaluation work without it.
"""

from .dataset import RcStreamDataset
from .evaluation import calculate_iou_match, evaluate_iou, post_process_output
from .models import GGCNN
from .pretrained import load_pretrained
from .splits import family_split, sample_seed
from .targets import draw_targets, normalise_depth, polygon

__all__ = ['GGCNN', 'RcStreamDataset', 'calculate_iou_match', 'draw_targets', 'evaluate_iou',
           'family_split', 'load_pretrained', 'normalise_depth', 'polygon', 'post_process_output', 'sample_seed']
