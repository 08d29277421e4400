"""PyTorch side of sgmgrasp: stream generated SGM depth into GG-CNN training and evaluation."""

from .evaluation import calculate_iou_match, evaluate_iou, post_process_output
from .models import GGCNN
from .targets import draw_targets, normalise_depth, polygon

__all__ = ['GGCNN', 'calculate_iou_match', 'draw_targets', 'evaluate_iou', 'normalise_depth',
           'polygon', 'post_process_output']
