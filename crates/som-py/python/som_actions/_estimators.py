"""GWR, Gamma-GWR and GNG as scikit-learn estimators over the Rust networks (``som_actions._core.Network``).

Constructor arguments are the network parameters, with the names and defaults of the Rust builders
(``GwrParams::new``, ``GammaGwrParams::new``, ``GngParams::new``; ``docs/algorithms/``) and of the CLI's
``bench-eval train`` (``epochs`` 1, seed 0), plus the training options. ``max_nodes`` has no default, as in
Rust: the network grows up to it.
"""

from __future__ import annotations

import json
import os
from typing import Any, Optional

import numpy as np
from sklearn.base import BaseEstimator

from . import _core

# The parameter names of each network, from the Rust table (``som_core::NetworkConfig``): a parameter
# added there reaches the JSON the estimators send and the keyword arguments read back from a model file.
# Each class's ``__init__`` spells them out (for ``help`` and editors); ``test_estimators.py`` holds the
# signatures to this list and to the Rust defaults.
_NETWORK_PARAMS = {kind: tuple(_core.network_fields(kind)) for kind in ("gwr", "gamma-gwr", "gng")}


def as_samples(X: Any, name: str = "X") -> np.ndarray:
    """``X`` as a 2-D float64 array: float64 input (any strides) is used in place, other numeric dtypes
    are converted once. Raises ``ValueError`` for another shape."""
    array = np.asarray(X, dtype=np.float64)
    if array.ndim != 2:
        raise ValueError(f"{name}: expected a 2-D array (samples x features), got shape {array.shape}")
    return array


class _GrowingNetwork(BaseEstimator):
    """What the three estimators share; see ``Gwr`` for the conventions."""

    _kind = ""

    # -- training ---------------------------------------------------------------------------------
    def _config_json(self) -> str:
        config: dict[str, Any] = {"network": self._kind}
        for name in _NETWORK_PARAMS[self._kind]:
            value = getattr(self, name)
            if value is not None:
                config[name] = list(value) if name == "context_weights" else value
        return json.dumps(config)

    def _seed(self) -> int:
        seed = 0 if self.random_state is None else self.random_state
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"random_state must be a non-negative int seed, got {seed!r}")
        return int(seed)

    def _label_names(self, y: Any, rows: int) -> Optional[list]:
        if y is None:
            return None
        values = list(np.asarray(y, dtype=object).ravel())
        if len(values) != rows:
            raise ValueError(f"y has {len(values)} labels for {rows} rows of X")
        names = []
        for v in values:
            if v is None or (isinstance(v, float) and np.isnan(v)):
                names.append(None)
            else:
                name = str(v)
                self._label_values_.setdefault(name, v)
                names.append(name)
        return names

    def _reset_context(self) -> bool:
        return True

    def fit(self, X: Any, y: Any = None) -> "_GrowingNetwork":
        """Builds a new network (initialised from ``X`` with seed ``random_state``) and trains it for
        ``epochs`` epochs over the rows of ``X`` in order; ``y`` (optional, one label a row, None for
        unlabelled rows) trains the label association. The GIL is released; Ctrl-C raises
        ``KeyboardInterrupt`` and leaves the estimator as it was."""
        X = as_samples(X)
        label_values = getattr(self, "_label_values_", None)
        self._label_values_ = {}
        try:
            labels = self._label_names(y, X.shape[0])
            net = _core.Network.build(self._config_json(), X, self._seed())
            history = net.train(
                X, labels, self.epochs, evaluate=self.evaluate, reset_context=self._reset_context()
            )
        except BaseException:
            if label_values is None:
                del self._label_values_
            else:
                self._label_values_ = label_values
            raise
        self._net = net
        self.history_ = history
        self.n_features_in_ = X.shape[1]
        return self

    def partial_fit(self, X: Any, y: Any = None) -> "_GrowingNetwork":
        """One online pass over the rows of ``X``, continuing from the current state (the first call
        builds the network from ``X``). The Gamma-GWR context carries on from the previous call; no
        end-of-training pruning is done and the per-epoch metrics get one entry per call (without the
        frozen quantization error, NaN). Feeding a data set in chunks gives the same network as ``fit`` with
        ``epochs=1`` when the initialisation does not draw from the data (``init="first"`` reads the first
        two rows, which the first chunk must hold)."""
        X = as_samples(X)
        first = not hasattr(self, "_net")
        if first:
            self._label_values_ = {}
        try:
            labels = self._label_names(y, X.shape[0])
            net = _core.Network.build(self._config_json(), X, self._seed()) if first else self._net
            step = net.train(X, labels, 1, evaluate=False, reset_context=False, finish=False)
        except BaseException:
            if first:
                del self._label_values_
            raise
        if first:
            self._net = net
            self.n_features_in_ = X.shape[1]
            self.history_ = step
        elif self.history_ is None:
            self.history_ = step
        else:
            epoch = self.history_["epoch"][-1] + 1
            step["epoch"] = step["epoch"] + epoch - 1
            self.history_ = {k: np.concatenate([self.history_[k], step[k]]) for k in step}
        return self

    # -- inference --------------------------------------------------------------------------------
    def _fitted(self) -> "_core.Network":
        net = getattr(self, "_net", None)
        if net is None:
            from sklearn.exceptions import NotFittedError

            raise NotFittedError(f"this {type(self).__name__} is not fitted yet; call fit first")
        return net

    def transform(self, X: Any) -> tuple[np.ndarray, np.ndarray]:
        """The frozen best-matching unit of each row: ``(node ids (int64), distances d_b (float64))``. The
        rows are one sequence (a Gamma-GWR carries its context from row to row)."""
        ids, distances, _ = self._fitted().bmus(as_samples(X))
        return ids, distances

    def predict(self, X: Any) -> np.ndarray:
        """The label of each row's best-matching unit (the majority of its label histogram), as the values
        given to ``fit``; None (in an object array) where the unit carries no label."""
        net = self._fitted()
        ids, _, _ = net.bmus(as_samples(X))
        node_labels = net.node_labels()
        values = getattr(self, "_label_values_", {})
        out = [None if node_labels[i] is None else values.get(node_labels[i], node_labels[i]) for i in ids]
        if any(v is None for v in out):
            return np.array(out, dtype=object)
        return np.array(out)

    def score(self, X: Any, y: Any = None) -> float:
        """With ``y``: the accuracy of ``predict`` (rows whose unit has no label count as wrong). Without:
        the negative mean quantization error ``-mean ||x - w_b||`` (higher is better, as scikit-learn's
        model selection expects)."""
        if y is None:
            return -self._fitted().quantization_error(as_samples(X))
        predicted = self.predict(X)
        expected = np.asarray(y, dtype=object).ravel()
        if len(expected) != len(predicted):
            raise ValueError(f"y has {len(expected)} labels for {len(predicted)} rows of X")
        return float(np.mean([p is not None and p == e for p, e in zip(predicted, expected)]))

    # -- fitted attributes ------------------------------------------------------------------------
    @property
    def weights_(self) -> np.ndarray:
        """Node weights, ``(n_nodes, n_features)``."""
        return self._fitted().weights()

    @property
    def edges_(self) -> np.ndarray:
        """Edges ``(n_edges, 3)``: node ``a``, node ``b`` (a < b) and the edge's age."""
        return self._fitted().edges()

    @property
    def n_nodes_(self) -> int:
        """Number of nodes."""
        return self._fitted().n_nodes

    @property
    def habituation_(self) -> Optional[np.ndarray]:
        """Habituation counters ``h_j`` (None for GNG)."""
        return self._fitted().habituation()

    @property
    def classes_(self) -> np.ndarray:
        """The label values seen in training, in order of first appearance."""
        net = self._fitted()
        values = getattr(self, "_label_values_", {})
        return np.array([values.get(n, n) for n in net.label_names()], dtype=object)

    @property
    def network_(self) -> "_core.Network":
        """The underlying Rust network."""
        return self._fitted()

    # -- files ------------------------------------------------------------------------------------
    def save(self, path: "os.PathLike[str] | str") -> None:
        """Writes the model file (the format of ``bench-eval train --out``) atomically. Label values are
        stored as their text; the training options (``epochs``, ...) are not stored."""
        self._fitted().save(os.fspath(path))

    @classmethod
    def load(cls, path: "os.PathLike[str] | str") -> "_GrowingNetwork":
        """Reads a model file (e.g. from ``bench-eval train``); the parameters come from the file."""
        return _from_network(_core.Network.load(os.fspath(path)), cls)


def _from_network(net: "_core.Network", cls: Optional[type] = None) -> _GrowingNetwork:
    classes = {"gwr": Gwr, "gamma-gwr": GammaGwr, "gng": Gng}
    expected = classes[net.kind]
    if cls is not None and cls is not _GrowingNetwork and cls is not expected:
        raise _core.ModelFileError(f"the file holds a {net.kind} network, not a {cls.__name__}")
    params = json.loads(net.params_json())
    kwargs = {k: params[k] for k in _NETWORK_PARAMS[net.kind] if k in params}
    estimator = expected(**kwargs)
    estimator._net = net
    estimator._label_values_ = {}
    estimator.history_ = None
    estimator.n_features_in_ = net.dim
    return estimator


def load(path: "os.PathLike[str] | str") -> _GrowingNetwork:
    """Reads a network model file (``bench-eval train --out``) as a ``Gwr``, ``GammaGwr`` or ``Gng``."""
    return _from_network(_core.Network.load(os.fspath(path)))


class Gwr(_GrowingNetwork):
    """Grow When Required (Marsland et al. 2002) as a scikit-learn estimator.

    Parameters are those of the Rust ``GwrParams`` (``docs/algorithms/``): ``max_nodes`` (required), the
    activity threshold a_T, the firing threshold h_T, the learning rates, the habituation rates and
    ``kappa``, ``habituation`` ("discrete" or "closed-form"; with "closed-form", its time constants
    ``bmu_tau`` and ``neighbor_tau``, None for Marsland's 3.33 and 14.3), ``max_edge_age``, ``init``
    ("random-samples", "first" or "bounding-box"), ``edge_aging`` ("bmu" or "global"), ``pruning``
    ("every-step" or "per-epoch") and ``label_decay``. Training options: ``epochs`` (passes over X),
    ``evaluate`` (the frozen quantization error after each epoch, in ``history_``) and ``random_state``
    (the int seed of the initialisation, default 0 as the CLI's ``--seed``; the same seed gives the same
    network; None is 0, so results are always reproducible).

    After ``fit``: ``weights_``, ``edges_``, ``n_nodes_``, ``habituation_``, ``classes_`` and
    ``history_`` (per-epoch metrics: a dict of arrays ``epoch``, ``nodes``, ``edges``, ``peak_nodes``,
    ``quantization_error``, ``online_quantization_error``, ``mean_activity``, ``mean_habituation``,
    ``insertions``, ``removals``, ``edge_removals``).
    """

    _kind = "gwr"

    def __init__(
        self,
        max_nodes: int,
        *,
        activity_threshold: float = 0.85,
        firing_threshold: float = 0.1,
        bmu_learning_rate: float = 0.1,
        neighbor_learning_rate: float = 0.01,
        bmu_habituation_rate: float = 0.3,
        neighbor_habituation_rate: float = 0.1,
        kappa: float = 1.05,
        habituation: str = "discrete",
        bmu_tau: Optional[float] = None,
        neighbor_tau: Optional[float] = None,
        max_edge_age: int = 200,
        init: str = "random-samples",
        edge_aging: str = "bmu",
        pruning: str = "every-step",
        label_decay: float = 0.0,
        epochs: int = 1,
        evaluate: bool = True,
        random_state: Optional[int] = 0,
    ):
        self.max_nodes = max_nodes
        self.activity_threshold = activity_threshold
        self.firing_threshold = firing_threshold
        self.bmu_learning_rate = bmu_learning_rate
        self.neighbor_learning_rate = neighbor_learning_rate
        self.bmu_habituation_rate = bmu_habituation_rate
        self.neighbor_habituation_rate = neighbor_habituation_rate
        self.kappa = kappa
        self.habituation = habituation
        self.bmu_tau = bmu_tau
        self.neighbor_tau = neighbor_tau
        self.max_edge_age = max_edge_age
        self.init = init
        self.edge_aging = edge_aging
        self.pruning = pruning
        self.label_decay = label_decay
        self.epochs = epochs
        self.evaluate = evaluate
        self.random_state = random_state


class GammaGwr(_GrowingNetwork):
    """Gamma-GWR (Parisi et al. 2017): a GWR whose nodes also hold K temporal contexts, as a scikit-learn
    estimator. The rows of X are one sequence, in order.

    Parameters: those of ``Gwr`` and ``context_depth`` (K), ``beta``, ``context_weights`` (K + 1 weights
    alpha, or None for the default) and ``context_rule`` ("gamma-memory" or "chapter-literal");
    ``context_reset`` ("each-sequence": the context is zeroed at each epoch start, or "never").
    """

    _kind = "gamma-gwr"

    def __init__(
        self,
        max_nodes: int,
        *,
        activity_threshold: float = 0.85,
        firing_threshold: float = 0.1,
        bmu_learning_rate: float = 0.1,
        neighbor_learning_rate: float = 0.01,
        bmu_habituation_rate: float = 0.3,
        neighbor_habituation_rate: float = 0.1,
        kappa: float = 1.05,
        habituation: str = "discrete",
        bmu_tau: Optional[float] = None,
        neighbor_tau: Optional[float] = None,
        max_edge_age: int = 200,
        init: str = "random-samples",
        edge_aging: str = "bmu",
        pruning: str = "every-step",
        label_decay: float = 0.0,
        context_depth: int = 1,
        beta: float = 0.7,
        context_weights: Optional[list] = None,
        context_rule: str = "gamma-memory",
        context_reset: str = "each-sequence",
        epochs: int = 1,
        evaluate: bool = True,
        random_state: Optional[int] = 0,
    ):
        self.max_nodes = max_nodes
        self.activity_threshold = activity_threshold
        self.firing_threshold = firing_threshold
        self.bmu_learning_rate = bmu_learning_rate
        self.neighbor_learning_rate = neighbor_learning_rate
        self.bmu_habituation_rate = bmu_habituation_rate
        self.neighbor_habituation_rate = neighbor_habituation_rate
        self.kappa = kappa
        self.habituation = habituation
        self.bmu_tau = bmu_tau
        self.neighbor_tau = neighbor_tau
        self.max_edge_age = max_edge_age
        self.init = init
        self.edge_aging = edge_aging
        self.pruning = pruning
        self.label_decay = label_decay
        self.context_depth = context_depth
        self.beta = beta
        self.context_weights = context_weights
        self.context_rule = context_rule
        self.context_reset = context_reset
        self.epochs = epochs
        self.evaluate = evaluate
        self.random_state = random_state

    def _reset_context(self) -> bool:
        if self.context_reset not in ("each-sequence", "never"):
            raise ValueError(
                f"context_reset = '{self.context_reset}' is not known; expected each-sequence or never"
            )
        return self.context_reset == "each-sequence"


class Gng(_GrowingNetwork):
    """Growing Neural Gas (Fritzke 1995) as a scikit-learn estimator, for comparison with GWR.

    Parameters are those of the Rust ``GngParams``: ``max_nodes`` (required), ``insertion_interval``
    (lambda), the learning rates, ``max_edge_age``, ``error_reduction`` (alpha), ``error_decay`` (d),
    ``init`` and ``label_decay``; training options as for ``Gwr``. ``habituation_`` is None.
    """

    _kind = "gng"

    def __init__(
        self,
        max_nodes: int,
        *,
        bmu_learning_rate: float = 0.2,
        neighbor_learning_rate: float = 0.006,
        max_edge_age: int = 50,
        init: str = "random-samples",
        label_decay: float = 0.0,
        insertion_interval: int = 100,
        error_reduction: float = 0.5,
        error_decay: float = 0.995,
        epochs: int = 1,
        evaluate: bool = True,
        random_state: Optional[int] = 0,
    ):
        self.max_nodes = max_nodes
        self.bmu_learning_rate = bmu_learning_rate
        self.neighbor_learning_rate = neighbor_learning_rate
        self.max_edge_age = max_edge_age
        self.init = init
        self.label_decay = label_decay
        self.insertion_interval = insertion_interval
        self.error_reduction = error_reduction
        self.error_decay = error_decay
        self.epochs = epochs
        self.evaluate = evaluate
        self.random_state = random_state
