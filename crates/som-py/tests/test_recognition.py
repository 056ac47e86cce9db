"""The recognition hierarchy from Python: training, batch and streaming inference, files, bad input."""

import pickle

import numpy as np
import pytest

import som_actions
from som_actions import ModelFileError, Recognizer

ACTIONS = ["walk", "wave", "squat"]
# Small layers, so that the suite stays fast; the architecture is the chapter's A.
SMALL = {
    "layers": {
        name: {"max_nodes": 60, "epochs": 1}
        for name in ["pose1", "motion1", "pose2", "motion2", "sts"]
    }
}


def synthetic(subject, repetition):
    return [
        som_actions.encode_joints(
            som_actions.synthetic_sequence(a, subject=subject, repetition=repetition, layout="cad60", seed=4),
            "cad60",
        )
        for a in ACTIONS
    ]


@pytest.fixture(scope="module")
def trained():
    sequences, labels = [], []
    for subject in range(2):
        sequences += synthetic(subject, 0)
        labels += ACTIONS
    return som_actions.train_recognizer(sequences, labels, overrides=SMALL, random_state=3)


def test_training_and_batch_prediction(trained):
    assert trained.class_names == sorted(ACTIONS)
    assert trained.pose_dim == 39
    assert [name for name, _ in trained.layers()][-1] == "sts"
    assert all(nodes >= 2 for _, nodes in trained.layers())
    test = synthetic(2, 1)
    predicted = [trained.predict_sequence(poses)["label"] for poses in test]
    # Three clearly different motions of an unseen synthetic person.
    assert sum(p == a for p, a in zip(predicted, ACTIONS)) >= 2
    out = trained.predict_sequence(test[0])
    assert len(out["frame_labels"]) == len(test[0])
    assert all(label is None for label in out["frame_labels"][: trained.warm_up])
    assert out["confidence"].shape == (len(test[0]),)


def test_stream_equals_batch(trained):
    poses = synthetic(2, 1)[1]
    batch = trained.predict_sequence(poses)
    stream = trained.stream()
    pushed = [stream.push(row) for row in poses]
    assert [p[0] for p in pushed] == batch["frame_labels"]
    np.testing.assert_array_equal([p[1] for p in pushed], batch["confidence"])
    assert stream.frames == len(poses)
    stream.reset()
    labels, confidence = stream.push_many(poses)
    assert labels == batch["frame_labels"]
    np.testing.assert_array_equal(confidence, batch["confidence"])
    # Raw joints pushed one frame at a time give the same labels as the encoded poses.
    raw = som_actions.synthetic_sequence("wave", subject=2, repetition=1, layout="cad60", seed=4)
    joints = trained.stream()
    assert [joints.push_joints(frame, "cad60")[0] for frame in raw] == batch["frame_labels"]


def test_a_model_of_the_joints_with_the_feet_streams_raw_joints_with_their_feet():
    def encoded(subject, repetition, feet):
        return [
            som_actions.encode_joints(
                som_actions.synthetic_sequence(
                    a, subject=subject, repetition=repetition, layout="ui-prmd", seed=5
                ),
                "ui-prmd",
                feet=feet,
            )
            for a in ACTIONS
        ]

    with_feet = encoded(0, 0, True)
    plain = encoded(0, 0, False)
    assert with_feet[0].shape[1] == 45
    np.testing.assert_array_equal(with_feet[0][:, :39], plain[0])
    model = som_actions.train_recognizer(with_feet, ACTIONS, overrides=SMALL, random_state=3)
    raw = som_actions.synthetic_sequence("wave", subject=1, repetition=1, layout="ui-prmd", seed=5)
    poses = som_actions.encode_joints(raw, "ui-prmd", feet=True)
    batch = model.predict_sequence(poses)
    stream = model.stream()
    assert [stream.push_joints(frame, "ui-prmd")[0] for frame in raw] == batch["frame_labels"]
    with pytest.raises(ValueError, match="no feet"):
        som_actions.encode_joints(np.zeros((3, 13, 3)), "common13", feet=True)


def test_labels_restricted_to_some_classes_in_batch_and_stream(trained):
    poses = synthetic(2, 1)[1]
    pair = trained.class_names[:2]
    batch = trained.predict_sequence(poses, among=pair)
    assert batch["label"] in pair
    assert all(label is None or label in pair for label in batch["frame_labels"])
    assert all(label is None or label in pair for _, label, _ in batch["decisions"])
    # The stream restricted the same way gives the same labels frame by frame.
    stream = trained.stream()
    stream.restrict(pair)
    assert [stream.push(row)[0] for row in poses] == batch["frame_labels"]
    stream.unrestrict()
    stream.reset()
    assert [stream.push(row)[0] for row in poses] == trained.predict_sequence(poses)["frame_labels"]
    # Unknown names and empty lists are errors naming what is wrong.
    with pytest.raises(ValueError, match='"jump" is not one of the model.s classes'):
        trained.predict_sequence(poses, among=["jump"])
    with pytest.raises(ValueError, match="empty"):
        trained.predict_sequence(poses, among=[])
    with pytest.raises(ValueError, match='"jump"'):
        stream.restrict(["jump"])


def test_training_is_deterministic_and_seeded(trained):
    sequences = synthetic(0, 0) + synthetic(1, 0)
    labels = ACTIONS * 2
    again = som_actions.train_recognizer(sequences, labels, overrides=SMALL, random_state=3)
    assert again.to_bytes() == trained.to_bytes()
    other = som_actions.train_recognizer(sequences, labels, overrides=SMALL, random_state=4)
    assert other.to_bytes() != trained.to_bytes()


def test_pickle_save_and_load(trained, tmp_path):
    poses = synthetic(2, 1)[2]
    expected = trained.predict_sequence(poses)
    back = pickle.loads(pickle.dumps(trained))
    assert back.predict_sequence(poses)["frame_labels"] == expected["frame_labels"]
    trained.save(tmp_path / "rec.model")
    loaded = Recognizer.load(tmp_path / "rec.model")
    assert loaded.to_bytes() == trained.to_bytes()
    assert "[layers.sts]" in loaded.config_toml()


def test_bad_input_raises(trained, tmp_path):
    stream = trained.stream()
    with pytest.raises(ValueError, match="39"):
        stream.push(np.zeros(10))
    with pytest.raises(ValueError, match="(?i)finite|nan"):
        stream.push(np.full(39, np.nan))
    with pytest.raises(ValueError):
        stream.push_joints(np.zeros((7, 3)), "cad60")
    with pytest.raises(ValueError, match="layout"):
        stream.push_joints(np.zeros((15, 3)), "no-such-layout")
    with pytest.raises(ValueError):
        trained.predict_sequence(np.zeros((20, 5)))
    with pytest.raises(ValueError, match="not in class_names"):
        Recognizer.train([np.zeros((20, 39))], ["x"], "architecture-a", None, ["y"])
    with pytest.raises(ValueError, match="2 sequences but 1 labels"):
        som_actions.train_recognizer([np.zeros((20, 39))] * 2, ["x"])
    with pytest.raises(ValueError, match="unknown architecture"):
        som_actions.train_recognizer([np.zeros((20, 39))], ["x"], config="architecture-z")
    with pytest.raises(ValueError, match="max_nodes"):
        som_actions.train_recognizer(
            [np.zeros((20, 39))], ["x"], overrides={"layers": {"sts": {"max_nodes": "many"}}}
        )
    data = trained.to_bytes()
    (tmp_path / "cut.model").write_bytes(data[:-100])
    with pytest.raises(ModelFileError, match="cut.model"):
        Recognizer.load(tmp_path / "cut.model")
    som_actions.Gwr(10).fit(np.random.default_rng(0).random((20, 3))).save(tmp_path / "net.msgpack")
    with pytest.raises(ModelFileError, match="net.msgpack"):
        Recognizer.load(tmp_path / "net.msgpack")


def test_architecture_presets():
    a = som_actions.architecture_toml("architecture-a")
    assert "[layers.sts]" in a and "[layers.pose1]" in a
    assert som_actions.architecture_toml("architecture-b") != a


def test_ctrl_c_interrupts_a_long_training(ctrl_c):
    import time

    # One long random stream (a slow training), SIGINT from another thread as a terminal's Ctrl-C.
    stream = np.random.default_rng(5).random((60_000, 39))
    big = {"layers": {name: {"max_nodes": 2000, "epochs": 50} for name in ["pose1", "motion1", "pose2", "motion2", "sts"]}}
    start = time.perf_counter()
    ctrl_c(0.5)
    with pytest.raises(KeyboardInterrupt):
        som_actions.train_recognizer([stream], ["walk"], overrides=big, random_state=1)
    assert time.perf_counter() - start < 30


def test_from_first_pose_labels_every_frame(trained):
    import tomllib

    poses = synthetic(2, 1)[0]
    plain = trained.predict_sequence(poses)
    held = trained.predict_sequence(poses, from_first_pose=True)
    assert trained.warm_up > 0
    assert len(held["frame_labels"]) == len(poses)
    assert held["confidence"].shape == (len(poses),)
    assert all(label is not None for label in held["frame_labels"])
    assert held["decisions"][0][0] < trained.warm_up
    assert all(0 <= frame < len(poses) for frame, _, _ in held["decisions"])
    # Past the warm-up and the readout's window every frame's context is the sequence's own.
    window = tomllib.loads(trained.config_toml()).get("frame_window", 1)
    settled = trained.warm_up + window
    assert settled < len(poses)
    assert held["frame_labels"][settled:] == plain["frame_labels"][settled:]
    # Restricted labels take the held pose too.
    pair = trained.class_names[:2]
    among = trained.predict_sequence(poses, among=pair, from_first_pose=True)
    assert all(label in pair for label in among["frame_labels"])


def test_a_stream_from_the_first_pose_equals_the_batch(trained):
    poses = synthetic(2, 1)[1]
    batch = trained.predict_sequence(poses, from_first_pose=True)
    stream = trained.stream(from_first_pose=True)
    for _ in range(2):  # and again after a reset
        assert [stream.push(row)[0] for row in poses] == batch["frame_labels"]
        assert stream.frames == len(poses)
        stream.reset()
    assert trained.stream().push(poses[0])[0] is None
