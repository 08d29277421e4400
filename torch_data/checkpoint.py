"""Training checkpoints that survive being stopped: written atomically, checked on resume.

A checkpoint is one ``torch.save`` file (``checkpoint.pt`` in the run's folder) holding the
model, the optimiser, the learning-rate schedule, the step, the evaluation history, the running
counters, every RNG state of every rank (torch, numpy, Python, the augmentation generator; the
data order is a function of the seed and the step, see ``torch_data.order``) and the run's
*identity*: the recipe, the generator configs, the schedule and the hashes of the generated
training and held-out sets. A resumed run must have the same identity; any difference is refused
with the fields that differ named.

Atomic: the file is written to a temporary name in the same folder, flushed, fsynced and renamed
over the old one (and the folder fsynced), so a kill at any moment leaves either the previous
checkpoint or the new one, never a torn file.
"""

import json
import os
import random
import tempfile

import numpy as np
import torch

CHECKPOINT_NAME = 'checkpoint.pt'
# Bumped when the checkpoint's layout changes; an older layout is refused, never half-read.
CHECKPOINT_FORMAT = 1


class CheckpointMismatch(ValueError):
    """A checkpoint that belongs to another run (recipe, config, data or schedule)."""


def checkpoint_path(out_dir):
    return os.path.join(out_dir, CHECKPOINT_NAME)


def atomic_save(obj, path):
    """``torch.save(obj, path)`` such that ``path`` is always either the old file or the new."""
    folder = os.path.dirname(os.path.abspath(path))
    handle, temporary = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', dir=folder)
    try:
        with os.fdopen(handle, 'wb') as stream:
            torch.save(obj, stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
    directory = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def load_checkpoint(path):
    """The checkpoint at ``path`` (on the CPU), or a ValueError that says why it is unusable."""
    try:
        state = torch.load(path, map_location='cpu', weights_only=False)
    except Exception as error:
        raise ValueError(f"checkpoint {path} cannot be read: {error}") from error
    if not isinstance(state, dict) or state.get('format') != CHECKPOINT_FORMAT:
        found = state.get('format') if isinstance(state, dict) else type(state).__name__
        raise ValueError(f"checkpoint {path} has format {found!r}, this version reads "
                         f"{CHECKPOINT_FORMAT}")
    return state


def rng_states(augmentation):
    """Every random state the training loop draws from, for one process."""
    states = {'torch': torch.get_rng_state(), 'numpy': np.random.get_state(),
              'python': random.getstate(), 'augmentation': augmentation.get_state()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        states['cuda'] = torch.cuda.get_rng_state_all()
    return states


def restore_rng_states(states, augmentation):
    torch.set_rng_state(states['torch'])
    np.random.set_state(states['numpy'])
    random.setstate(states['python'])
    augmentation.set_state(states['augmentation'])
    if 'cuda' in states and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(states['cuda'])


def _flatten(value, prefix=''):
    """{dotted key: JSON-normalised leaf} of nested dicts, lists and tuples (list items are
    keyed by position, so tuples and lists compare alike)."""
    if isinstance(value, dict):
        items = sorted(value.items(), key=lambda item: str(item[0]))
    elif isinstance(value, (list, tuple)) and value:
        items = enumerate(value)
    else:
        return {prefix[:-1]: json.loads(json.dumps(value, default=str))}
    flat = {}
    for key, item in items:
        flat.update(_flatten(item, f"{prefix}{key}."))
    return flat


# Recorded but not compared: the generated data's hashes, not the library's version label,
# decide whether a checkpoint's data is still the data (a release that leaves the bytes alone
# resumes; one that changes them is refused by the pool hashes).
# `data_changes` lists the sittings that resumed on regenerated data whose hashes differ from the
# checkpoint's, accepted with --accept-data-change (train.accept_data_change).
INFORMATIONAL = ('library_version', 'data_changes')
# Fields added to the identity after runs had begun, with the value every run before them had:
# a checkpoint without one is of a run with that value (so it resumes where the value still is).
ADDED_FIELDS = {'recipe.inputs': 'depth', 'training_set.inputs': 'depth', 'held_out_set.inputs': 'depth'}


def identity_differences(saved, current):
    """Human-readable lines for every field in which two run identities differ."""
    old, new = _flatten(saved), _flatten(current)
    for key, value in ADDED_FIELDS.items():
        if key in new:
            old.setdefault(key, value)
    lines = []
    compared = (key for key in set(old) | set(new)
                if not any(key == field or key.startswith(field + '.') for field in INFORMATIONAL))
    for key in sorted(compared):
        if old.get(key, '<absent>') != new.get(key, '<absent>'):
            lines.append(f"{key}: {old.get(key, '<absent>')!r} in the checkpoint, "
                         f"{new.get(key, '<absent>')!r} now")
    return lines


def check_identity(path, saved, current):
    """Raise CheckpointMismatch naming each difference between a checkpoint's run and this one."""
    differences = identity_differences(saved, current)
    if differences:
        raise CheckpointMismatch(
            f"checkpoint {path} belongs to another run; it differs in "
            f"{len(differences)} field(s):\n  " + "\n  ".join(differences) +
            "\n(start the run in another --out folder, or pass --fresh to overwrite it)")
