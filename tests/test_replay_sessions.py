"""The replay's session table (`planecal.replay.sessions`) and the encoders' cyclic error
(`planecal.sim.EncoderConfig`): each at 0 is the rigid replay bit for bit, each does what its
model says (the MuJoCo table of a session is the truth's moved by the session's draw; a reading
is ``angle + A sin(angle + phase)``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from planecal.models import Bench
from planecal.models.geometric_errors import GeometricErrors
from planecal.models.lie import tilt_error
from planecal.replay.logs import read_logged
from planecal.replay.sessions import replay_sessions, session_truth

ROOT = Path(__file__).resolve().parents[1]
PLAYED = (4, 5, 2, 21)
"""Left-chain postures (three training, one held out) that play in ~1 s each
(tests/test_replay.py)."""


@pytest.fixture(scope="module")
def left_logs(real_logs):
    return read_logged("left", [real_logs / "left_train.csv"], [real_logs / "left_validation.csv"])


@pytest.fixture(scope="module")
def lab():
    from planecal.scenario import load_scenario

    return load_scenario(ROOT / "scenarios" / "talos_lab.toml")


def _truth(seed: int = 0) -> GeometricErrors:
    from planecal.campaign.stages.truth import sample_truth
    from planecal.scenario import load_scenario

    return sample_truth(load_scenario(ROOT / "scenarios" / "default.toml"), seed)


def test_sessions_are_the_files_the_training_file_keeps_the_truths_table(left_logs, lab):
    s = replay_sessions(left_logs, lab.experiment, 3)
    assert [(x.role, x.file_index, len(x.rows)) for x in s] == [
        ("train", 0, 21),
        ("validation", 0, 9),
    ]
    assert sorted(r for x in s for r in x.rows) == list(range(30))
    assert s[0].table_offset == (0.0, 0.0, 0.0) and all(s[1].table_offset)
    assert replay_sessions(left_logs, lab.experiment, 3) == s  # seeded
    assert replay_sessions(left_logs, lab.experiment, 4)[1].table_offset != s[1].table_offset


def test_session_draws_have_the_scenarios_sigmas(left_logs, lab):
    e = lab.experiment
    d = np.array([replay_sessions(left_logs, e, k)[1].table_offset for k in range(3000)])
    sigma = np.array(
        [1e-3 * e.session_table_z_sigma_mm] + 2 * [np.radians(e.session_table_tilt_sigma_deg)]
    )
    assert np.all(np.abs(d.std(axis=0) / sigma - 1) < 0.05), d.std(axis=0) / sigma
    assert np.all(np.abs(d.mean(axis=0)) < 0.1 * sigma)


def test_at_zero_no_session_moves_the_table(left_logs, lab):
    off = dataclasses.replace(
        lab.experiment, session_table_z_sigma_mm=0.0, session_table_tilt_sigma_deg=0.0
    )
    assert all(x.table_offset == (0.0, 0.0, 0.0) for x in replay_sessions(left_logs, off, 3))
    values = dict(_truth().values)
    assert session_truth(values, (0.0, 0.0, 0.0)) == values


def test_a_sessions_mujoco_table_is_the_truths_moved_by_its_offset():
    """The table-plane site of the session's MuJoCo scene is the nominal plane with the
    truth's error plus the offset; with a height offset alone, the face rises by it."""
    from planecal import sim

    bench, truth = Bench(), _truth(2)
    terms = truth.plane_terms("left_plane")
    offset = (0.0031, np.radians(0.2), np.radians(-0.1))

    def table(values) -> np.ndarray:
        scene = sim.build_scene(GeometricErrors(values), bench)
        d = mujoco.MjData(scene.model)
        mujoco.mj_forward(scene.model, d)
        s = scene.model.site("table_plane").id
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = d.site_xmat[s].reshape(3, 3), d.site_xpos[s]
        return T

    moved = table(session_truth(truth.values, offset))
    want = bench.table.plane_in_world() @ tilt_error(*(terms + np.asarray(offset)))
    assert np.allclose(moved, want, rtol=0, atol=1e-9)
    base = table(dict(truth.values))
    up = table(session_truth(truth.values, (0.0031, 0.0, 0.0)))
    # the face rises by the offset along the nominal table's normal (the plane error's z)
    n = bench.table.plane_in_world()[:3, 2]
    assert abs(n @ (up[:3, 3] - base[:3, 3]) - 0.0031) < 1e-12
    assert np.allclose(up[:3, :3], base[:3, :3], rtol=0, atol=1e-15)


def test_replay_plays_each_session_on_its_table(left_logs, tmp_path):
    """Default truth with a session table: the training contacts are the unmoved replay's bit
    for bit, the held-out one touched a table moved by its session's draw."""
    from planecal.replay.driver import replay_seed
    from planecal.scenario import load_scenario

    postures = [left_logs[i] for i in PLAYED]
    sc = load_scenario(ROOT / "scenarios" / "default.toml")
    moved = dataclasses.replace(
        sc,
        experiment=dataclasses.replace(
            sc.experiment, session_table_z_sigma_mm=3.0, session_table_tilt_sigma_deg=0.1
        ),
    )
    a = replay_seed(sc, "left", postures, 0, tmp_path / "a", workers=1)
    b = replay_seed(moved, "left", postures, 0, tmp_path / "b", workers=1)
    assert [c["reason"] for c in a.contacts + b.contacts] == ["ok"] * 8
    ja = json.loads((tmp_path / "a" / "contacts.json").read_text())
    jb = json.loads((tmp_path / "b" / "contacts.json").read_text())
    assert [c["session"] for c in jb["contacts"]] == [0, 0, 0, 1]
    assert jb["sessions"][0]["table_offset"] == {"z_mm": 0.0, "roll_deg": 0.0, "pitch_deg": 0.0}
    assert all(v != 0 for v in jb["sessions"][1]["table_offset"].values())
    assert [s["table_offset"]["z_mm"] for s in ja["sessions"]] == [0.0, 0.0]

    def enc(root, k):
        return json.loads((root / "contacts" / f"left_{k:05d}.json").read_text())["q_encoders"]

    for k in range(3):
        assert enc(tmp_path / "a", k) == enc(tmp_path / "b", k)
    assert np.abs(np.subtract(enc(tmp_path / "a", 3), enc(tmp_path / "b", 3))).max() > 1e-5
    # the held-out contact settled on its session's table, not on the training one
    T = np.asarray(jb["sessions"][1]["true_table_plane_in_world"])
    T0 = np.asarray(jb["true_table_plane_in_world"])
    assert not np.allclose(T, T0)
    assert jb["contacts"][3]["three_point"]


def test_encoder_reading_is_angle_plus_its_cyclic_error_and_zero_is_none():
    from planecal import sim
    from planecal.campaign.workers import build_robot, encoder_cyclic_phases
    from planecal.config import ExperimentConfig

    truth = _truth(1)
    phases = encoder_cyclic_phases(truth)
    assert len(phases) == 32 and phases == encoder_cyclic_phases(_truth(1))
    assert phases != encoder_cyclic_phases(_truth(2))
    amp = np.radians(0.05)
    e = ExperimentConfig(encoder_sigma_deg=0.0, encoder_cyclic_deg=0.05)
    robot = build_robot(e, Bench(), truth)
    assert robot.scene.options.encoders.cyclic_phase_rad == phases
    sc = robot.scene
    rng = np.random.default_rng(0)
    for _ in range(3):
        sc.data.qpos[7:] += rng.normal(0, 0.3, sc.model.nq - 7)
        mujoco.mj_forward(sc.model, sc.data)
        q = sc.data.sensordata[sc.enc_adr]
        assert np.allclose(
            robot.encoders(), q + amp * np.sin(q + np.asarray(phases)), rtol=0, atol=1e-12
        )
    off = build_robot(ExperimentConfig(encoder_sigma_deg=0.0), Bench(), truth)
    assert off.scene.options.encoders == sim.EncoderConfig()
    mujoco.mj_forward(off.scene.model, off.scene.data)
    assert np.array_equal(off.encoders(), off.scene.data.sensordata[off.scene.enc_adr])
    with pytest.raises(Exception, match="one phase per joint"):
        sim.EncoderConfig(cyclic_amplitude_rad=1e-4)
