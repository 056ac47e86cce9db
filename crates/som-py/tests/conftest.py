"""Shared fixtures: the embedded Iris copy, the repository root, the bench-eval binary."""

import os
import pathlib
import shutil
import signal
import threading

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
IRIS = ROOT / "crates" / "datasets" / "data" / "iris-minmax.csv"


def read_iris():
    """(X, y): the 150 min-max scaled Iris rows and their class (0, 1, 2, as text), as the CLI reads the
    file (no header; the last column labels the row)."""
    rows = [line.split(",") for line in IRIS.read_text().splitlines() if line.strip()]
    X = np.array([[float(v) for v in r[:-1]] for r in rows])
    y = np.array([r[-1].strip() for r in rows])
    return X, y


@pytest.fixture(scope="session")
def iris():
    return read_iris()


@pytest.fixture(scope="session")
def bench_eval():
    """The bench-eval binary: SOM_BENCH_EVAL (set by .ci/run), else one on PATH; skipped visibly without."""
    path = os.environ.get("SOM_BENCH_EVAL") or shutil.which("bench-eval")
    if not path or not os.path.exists(path):
        pytest.skip("bench-eval not found: set SOM_BENCH_EVAL to the built binary (.ci/run does)")
    return path


@pytest.fixture(scope="session")
def datasets_root():
    root = os.environ.get("SOM_DATASETS")
    if not root:
        pytest.skip("SOM_DATASETS is not set: the real-data test is skipped")
    return root


@pytest.fixture
def ctrl_c():
    """`ctrl_c(delay)` sends SIGINT to this process after `delay` seconds, as a terminal's Ctrl-C, with
    Python's KeyboardInterrupt handler in place for the test. A process started in the background by a
    non-interactive shell (`nohup ... &`, some CI runners) inherits SIGINT ignored, and Python then
    installs no handler of its own, so without this the signal would be lost and the test would hang."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timers = []

    def send(delay):
        timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
        timers.append(timer)
        timer.start()

    yield send
    for timer in timers:
        timer.cancel()
    signal.signal(signal.SIGINT, previous)
