"""GG-CNN models shipped with torch_data (``torch_data/weights/NAME.pt`` beside its model
card ``NAME.json``), loadable in one line::

    model, card = torch_data.load_pretrained('NAME')

The network is GG-CNN's own class, with the channel counts of the state dict
(``models.load_ggcnn``), its weights loaded strictly.
"""

import json
import os

import torch

from .models import load_ggcnn

PRETRAINED_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'weights')
# Every card must say these, so that a figure is never read without what it was measured on.
CARD_KEYS = ('recipe', 'data', 'steps', 'figures', 'commit')


def shipped_models(directory=PRETRAINED_DIR):
    """Names of the models in ``directory`` (those with both a card and weights)."""
    if not os.path.isdir(directory):
        return ()
    return tuple(sorted(name[:-5] for name in os.listdir(directory) if name.endswith('.json')
                        and os.path.exists(os.path.join(directory, name[:-5] + '.pt'))))


PRETRAINED = shipped_models()


def load_pretrained(name, directory=PRETRAINED_DIR):
    """(GG-CNN in eval mode, its model card) of shipped model ``name``."""
    names = shipped_models(directory)
    if name not in names:
        raise ValueError(f"no shipped model {name!r}; shipped: {', '.join(names) or 'none'}")
    with open(os.path.join(directory, name + '.json')) as handle:
        card = json.load(handle)
    missing = [key for key in CARD_KEYS if key not in card]
    if missing:
        raise ValueError(f"model card {name}.json lacks {', '.join(missing)}")
    state = torch.load(os.path.join(directory, name + '.pt'), map_location='cpu',
                       weights_only=True)
    return load_ggcnn(state).eval(), card
