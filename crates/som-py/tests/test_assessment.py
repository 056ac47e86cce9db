"""The assessor from Python: training, whole repetitions and live frames, files, bad input."""

import pickle

import numpy as np
import pytest

import som_actions
from som_actions import AssessmentModel, ModelFileError

QUICK = {"layer1_epochs": 2, "integration_epochs": 2, "calibration": {"inner_folds": 2}}


def squat(repetition, mistake=None):
    return som_actions.synthetic_sequence("squat", subject=0, repetition=repetition, mistake=mistake, seed=2)


@pytest.fixture(scope="module")
def model():
    return som_actions.train_assessor([squat(r) for r in range(4)], "ui-prmd", "m", random_state=1, params=QUICK)


def test_stream_equals_whole_repetition(model):
    wrong = squat(0, "knees-in")
    whole = model.assess(wrong, "ui-prmd")
    assert whole["feedback"].shape == (len(wrong),)
    assert np.all(np.isnan(whole["feedback"][:2])) and np.all(np.isfinite(whole["feedback"][2:]))
    stream = model.stream()
    frames = [stream.push(frame, "ui-prmd") for frame in wrong]
    assert stream.frames == len(wrong)
    assert frames[0].feedback is None and frames[0].joints == []
    np.testing.assert_array_equal([f.feedback for f in frames[2:]], whole["feedback"][2:])
    assert [f.mistake for f in frames] == [f.mistake for f in whole["frames"]]
    f = frames[-1]
    assert len(f.joints) == 13 and f.joint_feedback.shape == (13,) and f.corrections.shape == (13, 3)
    # Per-joint shares add up to the frame's feedback (sum_j f_j^2 = f^2).
    assert np.isclose(np.sqrt(np.sum(f.joint_feedback**2)), f.feedback)
    d = f.as_dict()
    assert set(d["joints"]) == set(f.joints) and d["feedback"] == f.feedback
    assert stream.continuation(5).shape == (5, 13, 3)
    stream.reset()
    assert stream.frames == 0
    many = stream.push_many(wrong, "ui-prmd")
    assert [m.as_dict() for m in many] == [f.as_dict() for f in frames]


def test_incorrect_repetitions_score_higher(model):
    correct = model.assess(squat(7), "ui-prmd")["score"]
    wrong = model.assess(squat(7, "too-shallow"), "ui-prmd")["score"]
    assert wrong > correct


def test_training_is_seeded_and_files_round_trip(model, tmp_path):
    again = som_actions.train_assessor([squat(r) for r in range(4)], "ui-prmd", "m", random_state=1, params=QUICK)
    assert again.to_bytes() == model.to_bytes()
    assert pickle.loads(pickle.dumps(model)).to_bytes() == model.to_bytes()
    model.save(tmp_path / "squat.model")
    loaded = AssessmentModel.load(tmp_path / "squat.model")
    assert loaded.to_bytes() == model.to_bytes()
    assert loaded.unit == "m" and loaded.threshold > 0 and len(loaded.node_counts) == 4
    assert '"layer1_epochs":2' in loaded.params_json()


def test_bad_input_raises(model, tmp_path):
    stream = model.stream()
    with pytest.raises(ValueError, match=r"expected shape \(22, 3\), got \[5, 3\]"):
        stream.push(np.zeros((5, 3)), "ui-prmd")
    with pytest.raises(ValueError, match="(?i)layout"):
        stream.push(np.zeros((22, 3)), "nope")
    bad = squat(0)
    bad[3, 4, 1] = np.nan
    with pytest.raises(ValueError, match="(?i)finite|nan"):
        model.assess(bad, "ui-prmd")
    with pytest.raises(ValueError):
        som_actions.train_assessor([squat(0)], "ui-prmd", "m", params={"layer1_epochs": "two"})
    data = model.to_bytes()
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0x10
    with pytest.raises(ModelFileError):
        AssessmentModel.from_bytes(bytes(flipped))
    (tmp_path / "half.model").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="half.model"):
        AssessmentModel.load(tmp_path / "half.model")


def test_incorrect_repetitions_calibrate_the_threshold(model):
    # The same correct repetitions and networks; incorrect ones move the threshold to the cut between the
    # classes, never below the correct-only one when they separate.
    bad = [squat(r, mistake="knees-in") for r in range(4)]
    labelled = som_actions.train_assessor(
        [squat(r) for r in range(4)], "ui-prmd", "m", random_state=1, params=QUICK, incorrect=bad
    )
    assert labelled.node_counts == model.node_counts
    assert labelled.threshold >= model.threshold
    with pytest.raises(ValueError, match="incorrect_groups"):
        som_actions.train_assessor(
            [squat(r) for r in range(4)], "ui-prmd", "m", params=QUICK, incorrect=bad, incorrect_groups=[0]
        )


def test_ctrl_c_interrupts_a_long_training(ctrl_c):
    import time

    many = [squat(r) for r in range(12)]
    # Every epoch is trained (no convergence rule, which would stop after a few), so the training lasts.
    slow = {"layer1_epochs": 400, "integration_epochs": 400, "convergence": None}
    start = time.perf_counter()
    ctrl_c(0.5)
    with pytest.raises(KeyboardInterrupt):
        som_actions.train_assessor(many, "ui-prmd", "m", params=slow)
    assert time.perf_counter() - start < 30
