"""``planecal replay``: the replayed CSV files, the table placement, and the read-back through
``planecal identify``. A few logged postures only (a replay of 4 contacts takes ~10 s)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planecal.calib.logs.joint_log import read_chain_postures, read_joint_log
from planecal.calib.logs.log_calibration import nominal_model
from planecal.cli import main
from planecal.models import Bench, get_chain
from planecal.replay.logs import REAL_JOINT_ORDER, chain_postures, csv_text, read_logged
from planecal.replay.table import logged_bench

ROOT = Path(__file__).resolve().parents[1]
PLAYED = {"train": (4, 5, 2), "validation": (21,)}
"""Left-chain postures (index over train then validation) that the replay's certificate passes
and that play in ~1 s each."""


@pytest.fixture(scope="module")
def left_logs(real_logs):
    return read_logged("left", [real_logs / "left_train.csv"], [real_logs / "left_validation.csv"])


def test_written_csv_reads_back_bit_for_bit_with_labels_and_side(tmp_path):
    rng = np.random.default_rng(3)
    rows = [
        (f"table/contact_{k:02d}", dict(zip(REAL_JOINT_ORDER, rng.normal(size=32))))
        for k in (7, 7, 31)
    ]
    path = tmp_path / "right_train.csv"
    path.write_text(csv_text("right", rows))
    log = read_joint_log(path)
    assert log.joint_names == REAL_JOINT_ORDER
    for k, (label, joints) in enumerate(rows):
        assert log.metadata[k] == (
            "gripper",
            "talos/right_gripper",
            "handle",
            label,
            "joint_states",
        )
        assert np.array_equal(log.angles_rad[k], [joints[j] for j in REAL_JOINT_ORDER])
    assert log.sides() == ["right"] * 3
    Q = read_chain_postures([path], ["right"])["right"]
    assert np.array_equal(Q[2], [rows[2][1][j] for j in get_chain("right").joints])


def test_real_format_header_is_the_left_train_logs(real_logs):
    first = (real_logs / "left_train.csv").read_text().splitlines()[0]
    assert csv_text("left", []).splitlines()[0] == first


@pytest.mark.parametrize("side", ["left", "right"])
def test_table_is_the_plane_fitted_to_the_logs_nominal_contact_frames(real_logs, side):
    logs = read_logged(
        side, [real_logs / f"{side}_train.csv"], [real_logs / f"{side}_validation.csv"]
    )
    Q = chain_postures(logs, side)
    assert len(Q) == {"left": 30, "right": 38}[side]
    bench = Bench()
    _, planes = nominal_model({side: Q}, bench)
    fit = bench.foot_in_world(side) @ planes[side].plane_in_foot
    T = logged_bench(side, Q, bench).table.plane_in_world()
    np.testing.assert_allclose(T[:3, :3], fit[:3, :3], atol=1e-12)  # same frame orientation
    assert abs(fit[:3, 2] @ (T[:3, 3] - fit[:3, 3])) < 1e-12  # its origin on the fitted plane
    # every logged contact point is on the table top, 0.12 m inside its edges
    table = logged_bench(side, Q, bench).table
    cm = nominal_model({side: Q}, bench)[0].chain(side)
    F = bench.foot_in_world(side)
    pts = np.array([(np.linalg.inv(T) @ F @ cm.foot_to_contact(q))[:2, 3] for q in Q])
    assert np.all(np.abs(pts) <= np.array(table.size_xy_m) / 2 - 0.12 + 1e-9)


def test_replayed_logs_read_back_through_identify(left_logs, tmp_path, capsys):
    from planecal.replay.driver import replay_seed
    from planecal.scenario import load_scenario

    postures = [left_logs[i] for i in (*PLAYED["train"], *PLAYED["validation"])]
    sc = load_scenario(ROOT / "scenarios" / "default.toml")
    r = replay_seed(sc, "left", postures, 0, tmp_path / "seed_0", workers=1)
    assert [c["reason"] for c in r.contacts] == ["ok"] * 4, r.contacts
    assert all(c["three_point"] for c in r.contacts)
    train, val = r.files["train"][0], r.files["validation"][0]
    assert (train.name, val.name) == ("left_train.csv", "left_validation.csv")
    # the CSV holds the recorded encoders: the records' chain joints, bit for bit
    log = read_joint_log(train)
    assert log.joint_names == REAL_JOINT_ORDER
    assert [m[3] for m in log.metadata] == [p.label for p in postures[:3]]
    for k in range(3):
        rec = json.loads((tmp_path / "seed_0" / "contacts" / f"left_{k:05d}.json").read_text())
        assert np.array_equal(log.chain_postures("left")[k], rec["q_encoders"])
        # ... and differ from the logged ones: the true robot settled on the true table
        assert np.abs(log.chain_postures("left")[k] - postures[k].chain_vector("left")).max() > 1e-4
    # the idle arm and the head were recorded too (all 32 encoders), near what was commanded
    assert (
        np.abs(
            log.angles_rad[0][7:14] - [postures[0].joints[j] for j in REAL_JOINT_ORDER[7:14]]
        ).max()
        < 0.05
    )
    code = main(
        [
            "identify",
            "--chain",
            "left",
            "--train",
            str(train),
            "--validate",
            str(val),
            "--method",
            "plane",
            "--out",
            str(tmp_path / "cal.urdf"),
            "--json",
        ]
    )
    assert code == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["left"]["n_postures"] == {"train": 3, "validation": 1}
    assert np.isfinite(rep["left"]["validation"]["after"]["rms"]["z_mm"])


def test_bad_input_exits_2_with_one_line(real_logs, tmp_path, capsys):
    args = [
        "replay",
        "--chain",
        "left",
        "--train",
        str(real_logs / "right_train.csv"),
        "--validate",
        str(real_logs / "left_validation.csv"),
        "--scenario",
        str(ROOT / "scenarios" / "default.toml"),
        "--out",
        str(tmp_path / "o"),
    ]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "right-gripper contact" in err[0]
    with pytest.raises(SystemExit) as e:
        main(args[:-2] + ["--seeds", "-1", "--out", str(tmp_path / "o")])
    assert e.value.code == 2
    assert "expected an integer >= 0" in capsys.readouterr().err


def test_effort_scale_reaches_the_actuators_the_servos_and_the_certificate():
    from planecal import sim
    from planecal.replay.players import scale_efforts

    robot = sim.SimRobot(sim.build_scene())
    m, pm = robot.scene.model, robot.planning.model
    j = m.joint("torso_2_joint").id
    iv = pm.joints[pm.getJointId("torso_2_joint")].idx_v
    before = (m.jnt_actfrcrange[j].copy(), robot.servo.effort_n_m.copy(), np.array(pm.effortLimit))
    scale_efforts(robot, 1.5)
    np.testing.assert_allclose(m.jnt_actfrcrange[j], 1.5 * before[0])
    np.testing.assert_allclose(robot.servo.effort_n_m, 1.5 * before[1])
    assert pm.effortLimit[iv] == pytest.approx(1.5 * before[2][iv]) == pytest.approx(117.0)
    np.testing.assert_array_equal(np.array(pm.effortLimit)[:6], before[2][:6])  # the base


def _model_bytes(m) -> np.ndarray:
    import mujoco

    buf = np.zeros(mujoco.mj_sizeModel(m), np.uint8)
    mujoco.mj_saveModel(m, None, buf)
    return buf


def test_talos_lab_scenario_builds_its_effects_and_zero_is_the_rigid_robot():
    """scenarios/talos_lab.toml's [experiment] reaches the replay's robot (series-elastic legs,
    torso and arms, passive hips, its effort scale); the same scenario with every effect at 0
    builds the campaign's robot bit for bit."""
    import dataclasses

    from planecal.campaign.workers import build_robot
    from planecal.models.geometric_errors import GeometricErrors
    from planecal.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "talos_lab.toml")
    e = sc.experiment
    assert e.effort_scale > 1 and e.leg_compliance_nm_per_rad > 0
    truth = GeometricErrors.zero()
    lab = build_robot(e, Bench(), truth).scene
    assert len(lab.elastic_joints) == 22 and len(lab.hip_flex_joints) == 4
    assert (
        lab.model.jnt_stiffness[lab.model.joint("leg_left_4_joint_elastic").id]
        == e.leg_compliance_nm_per_rad
    )
    off = dataclasses.replace(
        e,
        hip_flex_stiffness_nm_per_rad=0.0,
        leg_compliance_nm_per_rad=0.0,
        torso_compliance_nm_per_rad=0.0,
        arm_compliance_nm_per_rad=0.0,
    )
    a = build_robot(off, Bench(), truth).scene.model
    from planecal import sim

    c = sim.build_scene(truth, Bench()).model
    assert np.array_equal(_model_bytes(a), _model_bytes(c))


def test_replay_contact_options_hold_the_scenarios_force_and_relax_the_cop_bound():
    import dataclasses

    from planecal.replay.driver import REPLAY_CONTACT, replay_contact_options
    from planecal.scenario import load_scenario

    lab = load_scenario(ROOT / "scenarios" / "talos_lab.toml")
    o = replay_contact_options(lab)
    assert o.target_force_n == lab.experiment.contact_force_n == 30.0
    assert o.min_balance_margin_m == REPLAY_CONTACT["min_balance_margin_m"] < 0
    off = dataclasses.replace(
        lab, experiment=dataclasses.replace(lab.experiment, contact_force_n=0.0)
    )
    from planecal import sim

    assert replay_contact_options(off).target_force_n == sim.ContactConfig().target_force_n


def test_a_campaign_refuses_the_replay_only_keys_and_creates_nothing(tmp_path):
    """talos_lab's effort scale and contact force are the replay's: a campaign on it stops
    with one line naming the keys before it makes its folder (its series-elastic joints and
    hips a campaign's robot does build: `build_robot`)."""
    from planecal.campaign import Campaign
    from planecal.core.errors import ScenarioError
    from planecal.scenario import load_scenario

    with pytest.raises(
        ScenarioError, match=r"effort_scale, contact_force_n and session_table_\* are read by"
    ):
        Campaign(load_scenario(ROOT / "scenarios" / "talos_lab.toml"), tmp_path / "c")
    assert not (tmp_path / "c").exists()
