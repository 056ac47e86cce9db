"""The estimators: scikit-learn conventions, pickling, files, bad input, streaming, dtypes, the GIL."""

import inspect
import os
import pickle
import threading
import time

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV

import som_actions
from som_actions import GammaGwr, Gng, Gwr, ModelFileError

ESTIMATORS = [
    lambda: Gwr(60, activity_threshold=0.9, epochs=3, random_state=5),
    lambda: GammaGwr(60, activity_threshold=0.9, epochs=3, random_state=5),
    lambda: Gng(30, insertion_interval=20, epochs=3, random_state=5),
]
IDS = ["gwr", "gamma-gwr", "gng"]


def same_network(a, b):
    assert a.n_nodes_ == b.n_nodes_
    np.testing.assert_array_equal(a.weights_, b.weights_)
    np.testing.assert_array_equal(a.edges_, b.edges_)
    if a.habituation_ is None:
        assert b.habituation_ is None
    else:
        np.testing.assert_array_equal(a.habituation_, b.habituation_)


@pytest.mark.parametrize("kind,cls", [("gwr", Gwr), ("gamma-gwr", GammaGwr), ("gng", Gng)])
def test_defaults_are_the_rust_defaults(kind, cls):
    from som_actions._estimators import _NETWORK_PARAMS

    rust = som_actions.network_defaults(kind)
    signature = inspect.signature(cls.__init__).parameters
    assert set(rust) - {"network"} <= set(_NETWORK_PARAMS[kind]) <= set(signature)
    for name in _NETWORK_PARAMS[kind]:
        if name != "max_nodes":
            assert signature[name].default == rust.get(name), f"{kind}: {name}"
    assert signature["max_nodes"].default is inspect.Parameter.empty
    assert signature["epochs"].default == 1 and signature["random_state"].default == 0


@pytest.mark.parametrize("make", ESTIMATORS, ids=IDS)
def test_fit_gives_attributes_and_history(make, iris):
    X, y = iris
    est = make().fit(X, y)
    n = est.n_nodes_
    assert 2 <= n <= est.max_nodes
    assert est.weights_.shape == (n, 4)
    assert est.edges_.shape[1] == 3 and np.all(est.edges_[:, 0] < est.edges_[:, 1])
    assert np.all(est.edges_[:, :2] < n)
    if isinstance(est, Gng):
        assert est.habituation_ is None
    else:
        assert est.habituation_.shape == (n,)
    h = est.history_
    assert list(h["epoch"]) == [1, 2, 3]
    assert h["nodes"][-1] == n
    assert np.all(np.isfinite(h["quantization_error"]))
    assert np.isclose(-est.score(X), est.network_.quantization_error(X))
    assert sorted(est.classes_) == ["0", "1", "2"]


@pytest.mark.parametrize("make", ESTIMATORS, ids=IDS)
def test_pickle_round_trip(make, iris):
    X, y = iris
    est = make().fit(X, y)
    back = pickle.loads(pickle.dumps(est))
    same_network(est, back)
    assert back.get_params() == est.get_params()
    np.testing.assert_array_equal(back.predict(X), est.predict(X))
    # The pickled network continues exactly as the original.
    est.partial_fit(X[:40], y[:40])
    back.partial_fit(X[:40], y[:40])
    same_network(est, back)


@pytest.mark.parametrize("make", ESTIMATORS, ids=IDS)
def test_clone_keeps_parameters_and_drops_the_fit(make, iris):
    X, y = iris
    est = make().fit(X, y)
    copy = clone(est)
    assert copy.get_params() == est.get_params()
    assert not hasattr(copy, "_net")
    same_network(copy.fit(X, y), est)


def test_set_params_changes_training(iris):
    X, _ = iris
    small = Gwr(100, activity_threshold=0.5, epochs=2).fit(X).n_nodes_
    large = Gwr(100, epochs=2).set_params(activity_threshold=0.97).fit(X).n_nodes_
    assert large > small


def test_grid_search_over_two_parameters_on_iris(iris):
    X, y = iris
    grid = GridSearchCV(
        Gwr(200, epochs=5, random_state=1),
        {"activity_threshold": [0.3, 0.9], "max_edge_age": [50, 200]},
        cv=3,
    )
    order = np.random.default_rng(0).permutation(len(X))
    grid.fit(X[order], y[order])
    assert len(grid.cv_results_["params"]) == 4
    # A threshold of 0.3 keeps a handful of nodes and cannot tell the three classes apart as well.
    assert grid.best_params_["activity_threshold"] == 0.9
    assert grid.best_score_ > 0.85


@pytest.mark.parametrize("make", ESTIMATORS, ids=IDS)
def test_streaming_equals_batch(make, iris):
    X, y = iris
    batch = make().set_params(epochs=1, init="first").fit(X, y)
    stream = make().set_params(epochs=1, init="first")
    for start in range(0, len(X), 32):
        stream.partial_fit(X[start : start + 32], y[start : start + 32])
    same_network(batch, stream)
    assert list(stream.history_["epoch"]) == [1, 2, 3, 4, 5]
    np.testing.assert_array_equal(stream.predict(X), batch.predict(X))


@pytest.mark.parametrize("make", ESTIMATORS, ids=IDS)
def test_float32_and_float64_and_strided_input(make, iris):
    X, y = iris
    x32 = X.astype(np.float32)
    a = make().fit(x32, y)
    b = make().fit(x32.astype(np.float64), y)
    same_network(a, b)
    wide = np.zeros((X.shape[0], 8))
    wide[:, ::2] = X
    c = make().fit(wide[:, ::2], y)  # a strided view, read in place
    d = make().fit(np.ascontiguousarray(X), y)
    same_network(c, d)
    ids32, dist32 = a.transform(x32)
    ids64, dist64 = a.transform(x32.astype(np.float64))
    np.testing.assert_array_equal(ids32, ids64)
    assert dist32.dtype == np.float64 and np.array_equal(dist32, dist64)


def test_seed_decides_the_initialisation(iris):
    X, _ = iris
    a = Gwr(50, epochs=2, random_state=1).fit(X)
    b = Gwr(50, epochs=2, random_state=1).fit(X)
    c = Gwr(50, epochs=2, random_state=2).fit(X)
    same_network(a, b)
    assert not np.array_equal(a.weights_[:2], c.weights_[:2])


def test_predict_and_transform_agree(iris):
    X, y = iris
    est = Gwr(80, activity_threshold=0.9, epochs=5).fit(X, y)
    ids, dist = est.transform(X)
    assert ids.dtype == np.int64 and ids.shape == (150,) and np.all(dist >= 0)
    assert np.allclose(dist, np.linalg.norm(X - est.weights_[ids], axis=1))
    labels = est.network_.node_labels()
    assert list(est.predict(X)) == [labels[i] for i in ids]
    assert est.score(X, y) == np.mean(est.predict(X) == y)
    # Integer labels come back as integers.
    ints = Gwr(80, activity_threshold=0.9, epochs=5).fit(X, y.astype(int))
    assert ints.predict(X[:3]).dtype.kind == "i"


def test_unlabelled_nodes_predict_none():
    X = np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]])
    est = Gwr(10, activity_threshold=0.99, epochs=2, init="first").fit(X, [None, None, None, None])
    out = est.predict(X)
    assert out.dtype == object and all(v is None for v in out)
    assert est.score(X, ["a", "b", "c", "d"]) == 0.0


@pytest.mark.parametrize(
    "bad,match",
    [
        (np.zeros(5), "2-D array"),
        (np.zeros((0, 3)), "at least one row"),
        (np.array([[0.0, np.nan], [1.0, 1.0]]), "(?i)nan|finite"),
        (np.array([[0.0, np.inf], [1.0, 1.0]]), "(?i)inf|finite"),
        (np.array([["a", "b"]]), "(?i)could not convert|string"),
    ],
)
def test_bad_training_input_raises(bad, match):
    with pytest.raises(ValueError, match=match):
        Gwr(10).fit(bad)


def test_bad_parameters_raise_with_the_rust_message(iris):
    X, y = iris
    with pytest.raises(ValueError, match=r"activity_threshold must be in \(0, 1\], got 1.5"):
        Gwr(10, activity_threshold=1.5).fit(X)
    with pytest.raises(ValueError, match='init = "everywhere": unknown variant'):
        Gwr(10, init="everywhere").fit(X)
    with pytest.raises(ValueError, match="max_edge_age = -3"):
        Gwr(10, max_edge_age=-3).fit(X)
    with pytest.raises(ValueError, match="epochs must be at least 1"):
        Gwr(10, epochs=0).fit(X)
    with pytest.raises(ValueError, match="random_state"):
        Gwr(10, random_state=-1).fit(X)
    with pytest.raises(ValueError, match="labels for 150 rows"):
        Gwr(10).fit(X, y[:10])
    with pytest.raises(ValueError, match="context_reset"):
        GammaGwr(10, context_reset="sometimes").fit(X)
    est = Gwr(10).fit(X)
    with pytest.raises(ValueError, match="X has 3 columns; the network was trained on 4"):
        est.predict(X[:, :3])
    with pytest.raises(ValueError, match="(?i)nan|finite"):
        est.predict(np.full((2, 4), np.nan))
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        Gwr(10).predict(X)


def test_closed_form_habituation_keeps_its_time_constants(iris, tmp_path):
    X, _ = iris
    est = Gwr(30, habituation="closed-form", bmu_tau=2.5, neighbor_tau=9.0).fit(X)
    est.save(tmp_path / "m.msgpack")
    back = Gwr.load(tmp_path / "m.msgpack")
    assert (back.habituation, back.bmu_tau, back.neighbor_tau) == ("closed-form", 2.5, 9.0)
    assert Gwr(30, habituation="closed-form").fit(X).network_ is not None
    with pytest.raises(ValueError, match="bmu_tau.*closed-form"):
        Gwr(30, bmu_tau=2.5).fit(X)


def test_a_failed_partial_fit_adds_no_label(iris):
    X, y = iris
    est = Gwr(40).partial_fit(X, y)
    bad = X[:2].copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="(?i)nan|finite"):
        est.partial_fit(bad, ["new", "new"])
    assert sorted(est.network_.label_names()) == ["0", "1", "2"]
    fresh = Gwr(40)
    with pytest.raises(ValueError):
        fresh.partial_fit(bad, ["new", "new"])
    assert not hasattr(fresh, "_net")
    # After the failed first call it trains as a fresh estimator would.
    same_network(fresh.partial_fit(X, y), Gwr(40).partial_fit(X, y))


def test_a_failed_fit_leaves_the_estimator_as_it_was(iris):
    X, y = iris
    est = Gwr(40, epochs=2).fit(X, y)
    weights = est.weights_
    with pytest.raises(ValueError):
        est.fit(np.full((3, 4), np.nan), ["x", "y", "z"])
    np.testing.assert_array_equal(est.weights_, weights)
    assert sorted(est.classes_) == ["0", "1", "2"]


@pytest.mark.parametrize("make", ESTIMATORS, ids=IDS)
def test_save_and_load(make, iris, tmp_path):
    X, y = iris
    est = make().fit(X, y)
    path = tmp_path / "model.msgpack"
    est.save(path)
    back = type(est).load(path)
    same_network(est, back)
    assert som_actions.load(str(path)).get_params() == back.get_params()
    assert list(back.predict(X)) == [str(v) for v in est.predict(X)]
    for name, value in back.get_params().items():
        if name not in ("epochs", "evaluate", "random_state", "context_reset"):
            assert value == est.get_params()[name], name
    # No temporary file is left beside the model.
    assert os.listdir(tmp_path) == ["model.msgpack"]


def test_wrong_truncated_and_damaged_model_files_raise(iris, tmp_path):
    X, _ = iris
    Gwr(20).fit(X).save(tmp_path / "gwr.msgpack")
    data = (tmp_path / "gwr.msgpack").read_bytes()
    (tmp_path / "cut.msgpack").write_bytes(data[: len(data) // 2])
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0x40
    (tmp_path / "flip.msgpack").write_bytes(bytes(flipped))
    (tmp_path / "text.msgpack").write_text("network = 'gwr'\n")
    for name in ["cut", "flip", "text"]:
        with pytest.raises(ModelFileError, match=f"{name}.msgpack"):
            Gwr.load(tmp_path / f"{name}.msgpack")
    with pytest.raises(ModelFileError, match="holds a gwr network, not a Gng"):
        Gng.load(tmp_path / "gwr.msgpack")
    with pytest.raises(OSError, match="missing.msgpack"):
        Gwr.load(tmp_path / "missing.msgpack")
    with pytest.raises(ModelFileError):
        pickle.loads(pickle.dumps(Gwr(20).fit(X)).replace(data, bytes(flipped)))
    assert issubclass(ModelFileError, ValueError)


def test_fit_releases_the_gil():
    X = np.random.default_rng(0).random((60_000, 8))
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    thread = threading.Thread(target=count)
    thread.start()
    start = time.perf_counter()
    Gwr(300, activity_threshold=0.95, epochs=2).fit(X)
    elapsed = time.perf_counter() - start
    done.set()
    thread.join()
    during = [t for t in ticks if start < t < start + elapsed]
    # With the GIL held for the whole fit, the other thread would tick only at the signal checks.
    assert elapsed < 0.05 or len(during) > 0.3 * elapsed / 0.0011


def test_ctrl_c_interrupts_a_long_fit(ctrl_c):
    X = np.random.default_rng(1).random((200_000, 16))
    est = Gwr(2000, activity_threshold=0.99, epochs=50)
    # SIGINT from another thread, as a terminal's Ctrl-C arrives while the main thread is in the fit.
    start = time.perf_counter()
    ctrl_c(0.3)
    with pytest.raises(KeyboardInterrupt):
        est.fit(X)
    assert time.perf_counter() - start < 10
    assert not hasattr(est, "_net")
