"""Speed of the Python package against the CLI: `fit` on W2, and the per-call cost of pushing one frame.

- W2 (the shared `stream-39d-20k.csv`, Gamma-GWR K = 2 as in `cargo xtask perf`): `bench-eval train`'s own
  `us_per_sample` (training only, inside the process) against `GammaGwr(...).fit(X)` timed around the call
  (building the network, training, the metrics; `evaluate` off, as the CLI), `--runs` of each, alternating;
  medians and minima. Both must give the same network: the script checks the node counts and the weights.
- MiniSom (if installed): a 10 x 10 SOM trained on W2 one sample a step, the shared performance.md peer.
- One frame: `RecognizerStream.push(pose)` and `AssessorStream.push(frame, layout)` called from Python,
  against the same frames pushed in one call (`push_many`, a loop in Rust), per frame; the difference is
  what a Python call adds.

Not a test: timings on a shared machine are noisy. Run from the repository root with a release CLI:

    cargo build --release -p bench-eval
    python crates/som-py/bench/fit_w2.py --cli target/release/bench-eval --runs 9
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import tempfile
import time

import numpy as np

import som_actions
from som_actions import GammaGwr

ROOT = pathlib.Path(__file__).resolve().parents[3]
W2 = ROOT.parent / "shared" / "bench" / "stream-39d-20k.csv"
W2_PARAMS = dict(max_nodes=20000, activity_threshold=0.76, bmu_learning_rate=0.2, neighbor_learning_rate=0.001,
                 max_edge_age=600, init="first", edge_aging="global", pruning="per-epoch", context_depth=2,
                 beta=0.7)


def w2_runs(cli, data, X, runs, tmp):
    """`runs` CLI runs, Python fits and Python `Network.train` calls (the span the CLI times), alternating,
    so that the machine's load hits all alike: (the CLI's JSON summaries, the fits' seconds, the train
    calls' seconds, the last Python estimator)."""
    config = tmp / "w2.toml"
    config.write_text('network = "gamma-gwr"\n' + "".join(
        f"{k} = {json.dumps(v)}\n" for k, v in W2_PARAMS.items()))
    summaries, times, train_times, est = [], [], [], None
    config_json = json.dumps({"network": "gamma-gwr", **W2_PARAMS})

    def fit():
        nonlocal est
        est = GammaGwr(**W2_PARAMS, evaluate=False)
        start = time.perf_counter()
        est.fit(X)
        times.append(time.perf_counter() - start)

    def train():
        net = som_actions.Network.build(config_json, X, 0)
        start = time.perf_counter()
        net.train(X, None, 1, evaluate=False)
        train_times.append(time.perf_counter() - start)

    for i in range(runs):
        out = subprocess.run([cli, "train", "--config", str(config), "--input", str(data), "--epochs", "1",
                              "--seed", "0", "--out", str(tmp / "cli.msgpack")],
                             capture_output=True, text=True, check=True).stdout
        summaries.append(json.loads(out))
        # The call right after the CLI's process runs slower (about 10 % here: caches and the core the
        # process left), so the two Python calls take turns at being first.
        for step in (fit, train) if i % 2 == 0 else (train, fit):
            step()
    return summaries, times, train_times, est


def minisom_w2(X, runs):
    try:
        from minisom import MiniSom
    except ImportError:
        return None
    times = []
    for _ in range(runs):
        som = MiniSom(10, 10, X.shape[1], sigma=1.0, learning_rate=0.5, random_seed=0)
        start = time.perf_counter()
        som.train(X, len(X), random_order=False)
        times.append(time.perf_counter() - start)
    return times


def per_call(frames):
    """(us a push from Python, us a frame in one call) for the recogniser and the assessor."""
    poses, labels = [], []
    for subject in range(2):
        for action in ["walk", "wave", "squat"]:
            raw = som_actions.synthetic_sequence(action, subject=subject, layout="cad60", seed=1)
            poses.append(som_actions.encode_joints(raw, "cad60"))
            labels.append(action)
    small = {"layers": {n: {"max_nodes": 100} for n in ["pose1", "motion1", "pose2", "motion2", "sts"]}}
    rec = som_actions.train_recognizer(poses, labels, overrides=small, random_state=0)
    stream_input = np.concatenate(poses * (frames // sum(len(p) for p in poses) + 1))[:frames]
    rows = list(stream_input)
    out = {}
    for name, run in [
        ("recogniser push", lambda: [s.push(r) for s in [rec.stream()] for r in rows]),
        ("recogniser push_many", lambda: rec.stream().push_many(stream_input)),
    ]:
        best = min(_timed(run) for _ in range(5))
        out[name] = best * 1e6 / frames
    squats = [som_actions.synthetic_sequence("squat", repetition=r, seed=2) for r in range(4)]
    model = som_actions.train_assessor(squats, "ui-prmd", "m", params={"layer1_epochs": 2, "integration_epochs": 2,
                                                                     "calibration": {"inner_folds": 2}})
    rep = np.concatenate(squats * (frames // sum(len(s) for s in squats) + 1))[:frames]
    frames_list = list(rep)
    for name, run in [
        ("assessor push", lambda: [a.push(f, "ui-prmd") for a in [model.stream()] for f in frames_list]),
        ("assessor push_many", lambda: model.stream().push_many(rep, "ui-prmd")),
    ]:
        best = min(_timed(run) for _ in range(5))
        out[name] = best * 1e6 / frames
    return out


def _timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli", default=os.environ.get("SOM_BENCH_EVAL", str(ROOT / "target/release/bench-eval")))
    parser.add_argument("--data", default=str(W2))
    parser.add_argument("--runs", type=int, default=9)
    parser.add_argument("--frames", type=int, default=20000)
    args = parser.parse_args()
    X = np.loadtxt(args.data, delimiter=",")
    n = len(X)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        cli, py_times, train_times, est = w2_runs(args.cli, args.data, X, args.runs, tmp)
        cli_net = som_actions.load(tmp / "cli.msgpack")
    assert cli_net.n_nodes_ == est.n_nodes_ and np.array_equal(cli_net.weights_, est.weights_), "not the same network"
    cli_us = [r["us_per_sample"] for r in cli]
    py_us = [t * 1e6 / n for t in py_times]
    train_us = [t * 1e6 / n for t in train_times]
    print(f"W2, {n} samples, {args.runs} alternating runs each; {cli[0]['peak_nodes']} peak / {cli[0]['nodes']} "
          "final nodes in both; us a sample, median / min, and the ratio to the CLI's:")
    for name, v in [("CLI train (training only)", cli_us), ("Python Network.train (the same span)", train_us),
                    ("Python GammaGwr.fit (the whole call)", py_us)]:
        print(f"  {name}: {statistics.median(v):.2f} / {min(v):.2f}; "
              f"{statistics.median(v) / statistics.median(cli_us):.3f} / {min(v) / min(cli_us):.3f}")
    mini = minisom_w2(X, max(1, args.runs // 3))
    if mini is not None:
        print(f"MiniSom 10x10 on W2: {statistics.median(mini) * 1e6 / n:.1f} us a sample")
    calls = per_call(args.frames)
    for name, us in calls.items():
        print(f"{name}: {us:.2f} us a frame")
    print(f"overhead of a Python call: recogniser {calls['recogniser push'] - calls['recogniser push_many']:.2f} us, "
          f"assessor {calls['assessor push'] - calls['assessor push_many']:.2f} us a frame")


if __name__ == "__main__":
    main()
