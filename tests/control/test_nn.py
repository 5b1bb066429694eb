"""NN tracker, pure pursuit, mark following, weights loading and reproducible training."""

from __future__ import annotations

import json
import math
import socket
from pathlib import Path

import numpy as np
import pytest

from control import (
    Command,
    ControlError,
    NNTracker,
    PurePursuit,
    TrackerConfig,
    VehicleParams,
    VehicleState,
)
from control.nn import FEATURE_NAMES, features
from control.pursuit import PathBatch, track_state
from control.train import TrainConfig, evaluate, heldout_set, random_marks, train
from control.vehicle import step_vehicle


def straight_marks(length: float = 12.0, heading: float = 0.0) -> np.ndarray:
    s = np.arange(2.0, length + 1e-9, 2.0)
    return np.column_stack([s * math.cos(heading), s * math.sin(heading), np.full(len(s), heading)])


@pytest.fixture(scope="module")
def shipped() -> NNTracker:
    return NNTracker.load_default()


def test_load_default_needs_no_network(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_network(*args: object, **kwargs: object) -> None:
        raise OSError("network access attempted")

    monkeypatch.setattr(socket.socket, "connect", no_network)
    monkeypatch.setattr(socket.socket, "connect_ex", no_network)
    monkeypatch.setattr(socket, "create_connection", no_network)
    monkeypatch.setattr(socket, "getaddrinfo", no_network)
    tr = NNTracker.load_default()
    assert tr.layers[0][0].shape[1] == tr.n_inputs == len(FEATURE_NAMES) and tr.uses_gear
    assert tr.layers[-1][0].shape[0] == 2
    assert tr.meta["features"] == list(FEATURE_NAMES)
    assert "train_config" in tr.meta and "metrics" in tr.meta


def test_missing_and_corrupt_weights_raise_control_error(tmp_path: Path) -> None:
    with pytest.raises(ControlError, match="not found.*train-nn"):
        NNTracker.load(tmp_path / "nope.pt")
    base = importlib_data()
    (tmp_path / "bad.json").write_text((base / "tracker.json").read_text())
    (tmp_path / "bad.pt").write_bytes(b"this is not a torch file")
    with pytest.raises(ControlError, match="corrupt"):
        NNTracker.load(tmp_path / "bad.pt")
    (tmp_path / "half.pt").write_bytes((base / "tracker.pt").read_bytes()[:200])
    (tmp_path / "half.json").write_text((base / "tracker.json").read_text())
    with pytest.raises(ControlError, match="corrupt"):
        NNTracker.load(tmp_path / "half.pt")
    (tmp_path / "js.pt").write_bytes((base / "tracker.pt").read_bytes())
    (tmp_path / "js.json").write_text("{not json")
    with pytest.raises(ControlError, match="JSON"):
        NNTracker.load(tmp_path / "js.pt")


def test_npz_weights_equal_the_torch_ones_and_load_without_torch(tmp_path: Path) -> None:
    import subprocess
    import sys

    base = importlib_data()
    pt = NNTracker.load(base / "tracker.pt")
    npz = NNTracker.load(base / "tracker.npz")
    assert len(pt.layers) == len(npz.layers)
    for (w0, b0), (w1, b1) in zip(pt.layers, npz.layers, strict=True):
        np.testing.assert_array_equal(w0, w1)
        np.testing.assert_array_equal(b0, b1)
    code = (
        "import sys; from control import NNTracker; NNTracker.load_default(); "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    (tmp_path / "bad.json").write_text((base / "tracker.json").read_text())
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ControlError, match="corrupt"):
        NNTracker.load(tmp_path / "bad.npz")


def importlib_data() -> Path:
    import importlib.resources

    return Path(str(importlib.resources.files("control").joinpath("data")))


def test_heldout_paths_with_shipped_weights(shipped: NNTracker) -> None:
    """On held-out car-park paths the NN passes every mark and stops at the last one.

    Limits: 0.5 m mark miss (a 1.8 m car in a 2.5 m bay has 0.35 m each side, the start itself
    is up to 0.4 m off the path); final position within the stop tolerance 0.3 m; final heading
    within 10 deg (0.4 m of corner swing over the 4.5 m body); standing at the end.
    """
    paths, starts = heldout_set(seed=2024, n=10, sharp_prob=0.0)
    nn = evaluate(shipped, paths, starts)
    pp = evaluate(PurePursuit(shipped.config), paths, starts)
    for row in nn.rows:
        assert row["done"] == 1.0
        assert row["worst_mark_miss"] < 0.5
        assert row["final_pos_err"] < 0.3
        assert row["final_heading_err"] < math.radians(10)
        assert row["final_speed"] <= shipped.config.stop_speed
    # imitation: on the same paths the NN tracks about as well as its expert
    assert nn.summary["mean_cte_mean"] < 1.5 * pp.summary["mean_cte_mean"] + 0.02
    assert nn.summary["max_cte_max"] < pp.summary["max_cte_max"] + 0.15


def test_tracker_interface_mark_index_and_done() -> None:
    marks = straight_marks(10.0)
    for tracker in (PurePursuit(), NNTracker.load_default()):
        s = VehicleState(-1.0, 0.2, 0.05)
        seen, done_steps = [], []
        for _ in range(400):
            cmd, idx, done = tracker.command(s, marks)
            seen.append(idx)
            done_steps.append(done)
            if done:
                assert cmd.accel == -tracker.params.max_decel
            s = step_vehicle(s, cmd, 0.1, tracker.params)
        assert seen == sorted(seen), "mark index must never go back"
        assert seen[0] == 0 and seen[-1] == len(marks) - 1
        first_done = done_steps.index(True)
        assert all(done_steps[first_done:]), "done must stay set"
        assert abs(s.x - marks[-1, 0]) < 0.3 and abs(s.y) < 0.1 and s.v == 0.0
        tracker.reset()
        _, idx, done = tracker.command(VehicleState(-1.0, 0.0, 0.0), marks)
        assert idx == 0 and not done


def test_single_mark_and_bad_marks() -> None:
    pp = PurePursuit()
    s = VehicleState(0.0, 0.0, 0.0)
    mark = np.array([[4.0, 0.0, 0.0]])
    for _ in range(300):
        cmd, idx, done = pp.command(s, mark)
        s = step_vehicle(s, cmd, 0.1, pp.params)
    assert done and idx == 0 and abs(s.x - 4.0) < 0.3
    with pytest.raises(ControlError, match=r"\(m, 3\)"):
        pp.command(s, np.zeros((3, 2)))
    with pytest.raises(ControlError, match="non-finite"):
        pp.command(s, np.array([[0.0, np.nan, 0.0]]))


def test_projection_progress_and_sign() -> None:
    marks = straight_marks(8.0)  # marks at x = 2, 4, 6, 8 on the x axis, heading 0
    paths = PathBatch([marks])
    x, y, psi = np.array([3.0, 5.0]), np.array([0.5, -0.25]), np.array([0.1, -0.2])
    two = PathBatch([marks, marks])
    ts = track_state(two, np.zeros(2, dtype=np.int64), x, y, psi, reach_tol=0.3)
    approach = 5.0  # [m] virtual straight before the first mark
    assert np.allclose(ts.s, approach + x - 2.0)
    assert np.allclose(ts.cross, y)  # left of the path is positive
    assert np.allclose(ts.heading_err, psi)
    assert np.allclose(ts.d_left, 8.0 - x)
    assert list(ts.mark) == [1, 2]  # next marks: x=4 and x=6
    assert paths.total[0] == pytest.approx(approach + 6.0)


def test_features_invariant_to_rigid_motion() -> None:
    rng = np.random.default_rng(5)
    marks = random_marks(rng)
    th, off = 0.9, np.array([12.0, -3.0])
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    moved = np.column_stack([marks[:, :2] @ rot.T + off, marks[:, 2] + th])
    state = np.array([marks[1, 0] + 0.3, marks[1, 1] - 0.2])
    st2 = rot @ state + off
    psi = marks[1, 2] + 0.1
    f = []
    for m, (px, py), h in ((marks, state, psi), (moved, st2, psi + th)):
        p = PathBatch([m])
        args = (np.array([px]), np.array([py]), np.array([h]))
        ts = track_state(p, np.zeros(1, dtype=np.int64), *args, 0.3)
        f.append(features(p, ts, *args, np.array([1.2]), np.array([0.1]), VehicleParams()))
    assert f[0].shape == (1, len(FEATURE_NAMES))
    assert np.allclose(f[0], f[1], atol=1e-9)


def test_tiny_training_is_deterministic(tmp_path: Path) -> None:
    cfg = TrainConfig(
        n_paths=4,
        n_forward_manoeuvre=1,
        n_reverse=2,
        n_short_forward=1,
        rounds=1,
        epochs_first=1,
        epochs_per_round=1,
        max_steps=120,
        n_eval=0,
    )
    a = train(cfg, seed=3, out=tmp_path / "a.pt", progress=False)
    b = train(cfg, seed=3, out=None, progress=False)
    c = train(cfg, seed=4, out=None, progress=False)
    assert len(a.losses) == 2 and all(math.isfinite(x) for x in a.losses)
    assert a.losses == b.losses
    assert a.losses != c.losses
    meta = json.loads((tmp_path / "a.json").read_text())
    assert meta["seed"] == 3 and meta["losses"] == a.losses
    assert meta["train_config"]["n_paths"] == 4
    loaded = NNTracker.load(tmp_path / "a.pt")
    assert a.tracker is not None
    f = np.random.default_rng(0).normal(size=(5, len(FEATURE_NAMES)))
    (s1, a1), (s2, a2) = loaded.predict(f), a.tracker.predict(f)
    # the file stores float32 weights; training keeps float64
    assert np.allclose(s1, s2, atol=1e-5) and np.allclose(a1, a2, atol=1e-5)


def test_configs_validate() -> None:
    with pytest.raises(ControlError, match="cruise_speed"):
        TrackerConfig(cruise_speed=-1.0)
    with pytest.raises(ControlError, match="n_paths"):
        TrainConfig(n_paths=0)
    with pytest.raises(ControlError, match="unknown TrackerConfig keys"):
        TrackerConfig.from_dict({"warp": 9.0})
    assert TrackerConfig.from_dict(TrackerConfig().to_dict()) == TrackerConfig()
    assert isinstance(PurePursuit().command(VehicleState(0, 0, 0), straight_marks())[0], Command)
