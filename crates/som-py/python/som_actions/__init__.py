"""som_actions: growing self-organizing networks (GWR, Gamma-GWR, GNG), action recognition and motion
assessment, from the Rust crates of the som-actions workspace.

- ``Gwr``, ``GammaGwr``, ``Gng``: scikit-learn estimators (``fit``, ``partial_fit``, ``predict``,
  ``transform``, ``score``, ``get_params``/``set_params``, pickling, ``save``/``load`` in the CLI's model
  format). ``load(path)`` reads any network file written by ``bench-eval train``.
- ``Recognizer`` (train with ``train_recognizer``): the recognition hierarchy; ``Recognizer.stream()``
  labels frames one at a time. ``encode_joints`` turns joint positions into the protocols' 39 values.
- ``AssessmentModel`` (train with ``train_assessor``, or ``AssessmentModel.load`` a file of
  ``bench-eval assess-train``): per-frame, per-joint feedback on an exercise; ``stream()`` is live.
- ``load_skeletons`` (the datasets under ``SOM_DATASETS``), ``read_skeleton_csv`` (the CLI's skeleton
  CSV), ``synthetic_sequence`` (the seeded synthetic motion generator).
- ``ModelFileError`` (a ``ValueError``): a model file or bytes that cannot be read.

Inputs are numpy arrays: float64 arrays are read in place, others converted once. Bad input raises
``ValueError`` (or ``ModelFileError``, ``OSError``) with the Rust message; nothing panics.
"""

from __future__ import annotations

import json
from typing import Any, Optional, Sequence

import numpy as np

from . import _core
from ._core import (
    AssessmentModel,
    AssessorStream,
    Feedback,
    ModelFileError,
    Network,
    Recognizer,
    RecognizerStream,
    architecture_toml,
    load_skeletons,
    read_skeleton_csv,
    synthetic_sequence,
)
from ._estimators import GammaGwr, Gng, Gwr, load

__all__ = [
    "AssessmentModel",
    "AssessorStream",
    "Feedback",
    "GammaGwr",
    "Gng",
    "Gwr",
    "ModelFileError",
    "Network",
    "Recognizer",
    "RecognizerStream",
    "architecture_toml",
    "encode_joints",
    "load",
    "load_skeletons",
    "network_defaults",
    "read_skeleton_csv",
    "synthetic_sequence",
    "train_assessor",
    "train_recognizer",
]


def network_defaults(kind: str) -> dict:
    """The Rust defaults of ``kind`` ("gwr", "gamma-gwr", "gng") as a dict, parameters whose default is
    None (Gamma-GWR's ``context_weights``) left out (``max_nodes`` has none: 2)."""
    return {k: v for k, v in json.loads(_core.network_defaults(kind)).items() if v is not None}


def encode_joints(
    positions: Any, layout: str, confidence: Any = None, feet: bool = False
) -> np.ndarray:
    """The recognition protocols' encoding of joint positions ``(frames, joints, 3)`` of ``layout``
    ("cad60", "msr-action3d", "kinect-v1", "kinect-v2", "ui-prmd", "common13"): joints with confidence
    below 0.5 held at their last good position, then the 13 common joints relative to the hip centre,
    ``(frames, 39)``. With ``feet``, both feet (the ankles where the layout has them) relative to the
    same centre follow, ``(frames, 45)``: what a model chosen with the ``feet`` candidate reads
    (``common13`` has no feet: a ValueError)."""
    conf = None if confidence is None else np.asarray(confidence, dtype=np.float64)
    return _core.encode_joints(np.asarray(positions, dtype=np.float64), layout, conf, feet)


def train_recognizer(
    sequences: Sequence[Any],
    labels: Sequence[Any],
    config: str = "architecture-a",
    overrides: Optional[dict] = None,
    class_names: Optional[Sequence[str]] = None,
    random_state: Optional[int] = None,
) -> Recognizer:
    """Trains a recognition hierarchy on ``sequences`` (each ``(frames, pose_dim)``, e.g. from
    ``encode_joints``), one label per sequence. ``config``: "architecture-a", "architecture-b" or the
    TOML text of an architecture (``architecture_toml`` gives the presets'); ``overrides``: a dict merged
    into it, e.g. ``{"layers": {"sts": {"max_nodes": 500}}}``; ``random_state``: the architecture's
    ``seed`` (default: the config's). Deterministic for a given config and data."""
    overrides = dict(overrides or {})
    if random_state is not None:
        overrides["seed"] = int(random_state)
    seqs = [np.asarray(s, dtype=np.float64) for s in sequences]
    return _core.Recognizer.train(
        seqs,
        [str(label) for label in labels],
        config,
        json.dumps(overrides) if overrides else None,
        None if class_names is None else [str(c) for c in class_names],
    )


def train_assessor(
    sequences: Sequence[Any],
    layout: str,
    unit: str,
    random_state: int = 0,
    quick: bool = False,
    params: Optional[dict] = None,
    groups: Optional[Sequence[int]] = None,
    incorrect: Optional[Sequence[Any]] = None,
    incorrect_groups: Optional[Sequence[int]] = None,
) -> AssessmentModel:
    """Trains a motion-assessment model on correct repetitions (each ``(frames, joints, 3)`` of
    ``layout``, in ``unit``) with the parameters of ``bench-eval assess-train`` (seed ``random_state``;
    ``quick`` halves the epochs) and ``params`` merged into them (Rust field names, e.g.
    ``{"layer1_epochs": 3, "calibration": {"inner_folds": 2}}``). ``groups`` (one per repetition, e.g. the
    person) forms the calibration's inner folds. ``incorrect`` (with ``incorrect_groups`` in the same
    numbering) are incorrect repetitions: never trained on, they make each threshold the cut that best
    separates held-out correct from held-out incorrect repetitions. Ctrl-C interrupts the fit."""
    seqs = [np.asarray(s, dtype=np.float64) for s in sequences]
    bad = None if incorrect is None else [np.asarray(s, dtype=np.float64) for s in incorrect]
    return _core.AssessmentModel.train(
        seqs,
        layout,
        unit,
        int(random_state),
        quick,
        json.dumps(params) if params else None,
        None if groups is None else [int(g) for g in groups],
        bad,
        None if incorrect_groups is None else [int(g) for g in incorrect_groups],
    )
