"""Static joint torques at the table (`planecal.calib.model.joint_loads`) and the joint-group
compliance model (`planecal.calib.model.loaded`): torques against independent computations,
the model against the elastic one, and an injected compliance recovered from synthetic logs."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from planecal.calib.estimation.estimators import Method
from planecal.calib.logs.log_calibration import calibrate
from planecal.calib.model.elastic import ElasticChainModel, compliant_axes
from planecal.calib.model.joint_loads import static_loads
from planecal.calib.model.loaded import LoadedChainModel, joint_groups, with_torques
from planecal.calib.model.loads import gravity_ankle_wrench
from planecal.calib.model.synthetic import contact_postures, synthetic_torques
from planecal.core.errors import PlanecalError
from planecal.models import Bench, get_chain, load_pinocchio_model
from planecal.models.tree import revolute_axis

SIDES = ("left", "right")


@pytest.fixture(scope="module")
def robot():
    return load_pinocchio_model()


def _configurations(robot, n, seed):
    """Random whole-body configurations near half-sitting (legs bent, arms forward)."""
    rng = np.random.default_rng(seed)
    Q = np.zeros((n, robot.nq))
    for name, centre, spread in (
        ("leg_{s}_3_joint", -0.45, 0.3),
        ("leg_{s}_4_joint", 0.9, 0.4),
        ("leg_{s}_5_joint", -0.45, 0.2),
        ("arm_{s}_2_joint", 0.0, 0.4),
        ("arm_{s}_4_joint", -1.0, 0.5),
        ("torso_2_joint", 0.3, 0.3),
        ("torso_1_joint", 0.0, 0.3),
        ("arm_{s}_1_joint", 0.3, 0.5),
    ):
        for s in SIDES:
            j = robot.getJointId(name.format(s=s))
            Q[:, robot.joints[j].idx_q] = centre + spread * rng.uniform(-1, 1, n)
    return Q


def _normal(seed):
    n = np.array([0.0, 0.0, 1.0]) + np.random.default_rng(seed).normal(0, 0.03, 3)
    return n / np.linalg.norm(n)


@pytest.mark.parametrize("side", SIDES)
def test_without_hand_force_the_ankle_wrench_is_the_gravity_rules(robot, side):
    for q in _configurations(robot, 5, 1):
        _, w = static_loads(robot, q, side, Bench().contact_in_tool(side), _normal(2), 0.0)
        np.testing.assert_allclose(w, gravity_ankle_wrench(robot, q, side), atol=1e-9)


@pytest.mark.parametrize("side", SIDES)
def test_the_hand_force_adds_its_moment_about_each_torso_and_arm_axis(robot, side):
    """tau(F) - tau(0) on the upper joints is minus the moment of the hand force about the
    joint's axis (RNEA's torque balances the loads beyond the joint), computed here from the
    frames directly."""
    chain, contact = get_chain(side), Bench().contact_in_tool(side)
    data = robot.createData()
    for q in _configurations(robot, 4, 3):
        n = _normal(4)
        t0, _ = static_loads(robot, q, side, contact, n, 0.0)
        t1, _ = static_loads(robot, q, side, contact, n, 25.0)
        pin.framesForwardKinematics(robot, data, q)
        sole = data.oMf[robot.getFrameId(chain.foot_frame)]
        hand = data.oMf[robot.getFrameId(chain.tool_frame)] * pin.SE3(contact)
        f = sole.rotation @ (25.0 * n)
        for k, j in enumerate(chain.joints):
            if j in chain.leg_joints:
                continue
            jid = robot.getJointId(j)
            ax = data.oMi[jid].rotation[:, revolute_axis(robot, jid)]
            moment = np.cross(hand.translation - data.oMi[jid].translation, f) @ ax
            assert t1[k] - t0[k] == pytest.approx(-moment, abs=1e-9), j


@pytest.mark.parametrize("side", SIDES)
def test_leg_torques_are_minus_the_elastic_models_foot_side_moments(robot, side):
    """The elastic model walks the leg up from the sole with the ankle wrench and the leg links'
    gravity (CasADi); RNEA goes down from the pelvis with the floor's reactions. At a tiny
    compliance on every leg joint its deflection / c is the moment about each axis: minus the
    torque RNEA gives (leg 6, the ankle roll, is unloaded by the rule; checked too). The elastic
    model leaves the 10 g sole below the ankle sensor: so does the RNEA model here."""
    bench, chain = Bench(), get_chain(side)
    tiny = 1e-12
    axes = compliant_axes(side, (), chain.leg_joints, robot)
    cm = ElasticChainModel(
        side, bench.plane_in_foot(side), bench.contact_in_tool(side), robot, axes
    )
    soleless = robot.copy()
    for s in SIDES:
        f = robot.frames[robot.getFrameId(get_chain(s).foot_fixed_joint)]
        soleless.inertias[f.parentJoint] = robot.inertias[f.parentJoint] - f.placement.act(
            f.inertia
        )
    for q in _configurations(robot, 4, 5):
        tau, w = static_loads(soleless, q, side, bench.contact_in_tool(side), _normal(6), 30.0)
        qc = np.array([q[robot.joints[robot.getJointId(j)].idx_q] for j in chain.joints])
        d = cm.deflections(np.r_[qc, w][None], np.r_[np.zeros(108), np.full(6, tiny)])[0]
        moments = {a.joint: v / tiny for a, v in zip(cm.axes, d)}
        for k, j in enumerate(chain.joints[:6]):
            assert tau[k] == pytest.approx(-moments[j], abs=1e-8 * (1 + abs(tau[k]))), j


def test_bad_loads_inputs_are_one_clear_error(robot):
    q, c = np.zeros(robot.nq), Bench().contact_in_tool("left")
    with pytest.raises(PlanecalError, match="contact_force_n"):
        static_loads(robot, q, "left", c, np.array([0.0, 0, 1]), -1.0)
    with pytest.raises(PlanecalError, match="unit 3-vector"):
        static_loads(robot, q, "left", c, np.array([0.0, 0, 2]), 1.0)
    with pytest.raises(PlanecalError, match="lifts the robot"):
        static_loads(robot, q, "left", c, np.array([0.0, 0, 1]), 5000.0)


def _loaded(side, groups, robot):
    bench = Bench()
    return LoadedChainModel(
        side,
        bench.plane_in_foot(side),
        bench.contact_in_tool(side),
        robot,
        groups=joint_groups(side, groups),
    )


@pytest.mark.parametrize("side", SIDES)
def test_a_groups_compliance_turns_its_joints_by_minus_c_tau(robot, side):
    """The loaded model at compliances c equals the elastic model at q - c tau (the group's
    joints only); at c = 0 it is the elastic model."""
    bench = Bench()
    lm = _loaded(side, ("legs", "torso", "arm"), robot)
    el = ElasticChainModel(side, bench.plane_in_foot(side), bench.contact_in_tool(side), robot)
    rng = np.random.default_rng(8)
    U = contact_postures(lm, np.zeros(lm.ntheta), 6, rng)
    th_e = np.r_[np.zeros(108), 1 / 3000, 1 / 9000]
    c = np.array([1 / 8000, 1 / 20000, 1 / 5000])
    np.testing.assert_allclose(
        lm.measure(U, np.r_[th_e, 0, 0, 0]), el.measure(U[:, :21], th_e), atol=1e-14
    )
    mask = {g.name: np.array([j in g.joints for j in lm.joint_names]) for g in lm.groups}
    dq = -sum(ci * mask[g.name] * U[:, 21:] for ci, g in zip(c, lm.groups))
    Ue = np.hstack([U[:, :15] + dq, U[:, 15:21]])
    np.testing.assert_allclose(lm.measure(U, np.r_[th_e, c]), el.measure(Ue, th_e), atol=1e-14)
    assert np.abs(lm.measure(U, np.r_[th_e, c]) - lm.measure(U, np.r_[th_e, 0, 0, 0])).max() > 1e-4


def test_joint_groups_are_checked(robot):
    assert [g.name for g in joint_groups("right", ("legs", "torso", "arm"))] == [
        "right_legs",
        "torso",
        "arm_right",
    ]
    assert len(joint_groups("left", ("joints",))) == 14  # every chain joint but the ankle roll
    with pytest.raises(PlanecalError, match="joint groups must be distinct"):
        joint_groups("left", ("legs", "hands"))
    with pytest.raises(PlanecalError, match="overlap"):
        joint_groups("left", ("legs", "joints"))
    with pytest.raises(PlanecalError, match="pair up"):
        with_torques(np.zeros((3, 21)), np.zeros((2, 15)))


@pytest.mark.parametrize("side", SIDES)
def test_injected_group_compliances_are_recovered_from_synthetic_logs(robot, side):
    """Exact contacts of a loaded truth (geometric errors, hips 3000 / 9000, legs 8000, torso
    20000 N m/rad) with random torques: the calibration from the logs (plane fitted, then MAP at
    a 0.01 mm contact noise: every parameter estimated, so no base-parameter representation
    floor) recovers each group's compliance to 0.1 % and fits the contacts to 0.01 mm."""
    from planecal.calib import ErrorSigmas, GeometricErrors

    bench = Bench()
    truth = GeometricErrors.sample(3, ErrorSigmas(), (side,)).chain_theta(side)
    k = {"hip_y": 3000.0, "hip_x": 9000.0, "legs": 8000.0, "torso": 20000.0}
    true_model = _loaded(side, ("legs", "torso"), robot)
    theta = np.r_[truth, [1 / v for v in k.values()]]
    U = contact_postures(true_model, theta, 60, np.random.default_rng(9))
    assert np.abs(true_model.measure(U, theta)).max() < 1e-12
    method = Method("map", "gls", "contact", 1e-5)
    cal = calibrate({side: U}, method, bench, robot, groups=("legs", "torso"))
    for name, value in zip(true_model.compliance_names, theta[108:]):
        assert cal.result.compliance[name] == pytest.approx(value, rel=1e-3), name
    assert np.abs(cal.measure({side: U})[side]).max() < 1e-5


def test_synthetic_torques_have_the_logs_spread():
    T = synthetic_torques(4000, 15, 0)
    assert T.shape == (4000, 15)
    assert 28 < T.std() < 32


def _loaded_logs(tmp_path, side, theta, groups, n, seed):
    """Logs of exact contacts of a loaded truth whose torques are the ones ``planecal identify
    --model loaded`` computes from the written logs (the other joints at 0, the table normal
    fitted to the logs): projected onto the true contact manifold with the torques held, the
    torques recomputed, five times."""
    from conftest import write_talos_log

    from planecal.calib.logs.joint_log import read_chain_postures
    from planecal.calib.logs.loaded_logs import table_normals, with_static_loads
    from planecal.calib.model.synthetic import project_onto_contact

    robot, bench = load_pinocchio_model(), Bench()
    truth = _loaded(side, groups, robot)
    rigid = contact_postures(truth, np.r_[theta[:108], np.zeros(truth.ntheta - 108)], n, seed)
    Q = rigid[:, :15]

    def loads(Q):
        path = write_talos_log(tmp_path / "log.csv", side, Q)
        Q15 = read_chain_postures([path], [side], 1e-3)
        return with_static_loads(Q15, [path], table_normals(Q15, bench), 30.0, bench)[side]

    for _ in range(5):
        Q = project_onto_contact(truth, theta, loads(Q), 1e-14)[:, :15]
    return Q, np.abs(truth.measure(loads(Q), theta)).max()


FULL_GRID_CHOICES = [
    ((), "map (encoder noise 0.05 deg)"),
    (("legs",), "map (encoder noise 0.05 deg)"),
    (("torso",), "map (contact noise 1 mm)"),
    (("arm",), "map (encoder noise 0.05 deg)"),
    (("legs", "torso"), "map (contact noise 1 mm)"),
    (("legs", "torso", "arm"), "map (encoder noise 0.05 deg)"),
    (("joints",), "map (encoder noise 0.05 deg, compliance prior 0.000333 rad/(N m))"),
    (("joints",), "map (contact noise 1 mm, compliance prior 0.0001 rad/(N m))"),
    (("joints",), "map (contact noise 1 mm, compliance prior 3.33e-05 rad/(N m))"),
]
"""The noise each `LOADED_FAMILY` member's cross-validation chose in the test below over the
whole `NOISE_GRID` (measured at 9546f60; CV scores: the torso 0.109, legs + torso 0.124, the
others 0.171-0.223). Every choice is contact 1 mm or encoder 0.05 deg: the test's grid of those
two gives each member the same choice and score, so the same selection, in 54 fits, not 180."""


def test_identify_loaded_recovers_an_injected_torso_compliance_from_synthetic_logs(
    tmp_path, monkeypatch
):
    """``planecal identify --model loaded`` on exact contacts of a truth with geometric errors,
    hips 3000 / 9000 N m/rad and a torso of 5000 N m/rad: the cross-validation over every joint
    group family keeps the torso (its CV score the least), the torso's stiffness is recovered
    within 5 % and 2 std (measured 5171 +- 403), the hip pitch's within 2 %, every other
    group's compliance is near zero (stiffer than 1e6 N m/rad or negative by as little); the
    held-out z RMS is under 1 mm and a fifth of the nominal's (measured 0.41 mm: MAP's prior at
    1 mm of contact noise). The truth measures its logs to 0.1 mm (their torques are its). The
    noise grid is the two noises the full grid's CV chose (`FULL_GRID_CHOICES`), which the
    selection report must show again."""
    import json

    from conftest import write_talos_log

    from planecal.calib import ErrorSigmas, GeometricErrors
    from planecal.calib.logs import crossval, loaded_logs
    from planecal.cli import main

    grid = (crossval.NOISE_GRID[0], crossval.NOISE_GRID[4])
    assert [crossval.noise_candidates(grid)[i].label for i in (0, 1)] == [
        "map (contact noise 1 mm)",
        "map (encoder noise 0.05 deg)",
    ]
    monkeypatch.setattr(loaded_logs, "NOISE_GRID", grid)
    side = "left"
    geo = GeometricErrors.sample(4, ErrorSigmas(), (side,)).chain_theta(side)
    theta = np.r_[geo, 1 / 3000, 1 / 9000, 1 / 5000]
    Q, gap = _loaded_logs(tmp_path, side, theta, ("torso",), 40, 12)
    train = write_talos_log(tmp_path / "train.csv", side, Q[:30])
    held = write_talos_log(tmp_path / "held.csv", side, Q[30:])
    args = ["identify", "--chain", side, "--train", train, "--validate", held, "--model"]
    args += ["loaded", "--cv-folds", "2", "--out", tmp_path / "out" / "cal.urdf", "--json"]
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main([str(a) for a in args]) == 0
    r = json.loads(buf.getvalue())
    assert r["joint_groups"] == ["torso"]
    sel = r["method_selection"]["candidates"]
    assert [(tuple(c["groups"]), c["method"]) for c in sel] == FULL_GRID_CHOICES
    assert min(sel, key=lambda c: c["score"])["groups"] == ["torso"]
    comp = {a["name"]: a for a in r["compliance"].values()}
    torso = comp["torso"]
    assert torso["estimate_nm_per_rad"] == pytest.approx(5000, rel=0.05)
    assert abs(torso["estimate_nm_per_rad"] - 5000) < 2 * torso["std_nm_per_rad"]
    assert comp[f"{side}_hip_flex_y"]["estimate_nm_per_rad"] == pytest.approx(3000, rel=0.02)
    for name, a in comp.items():
        if name not in ("torso", f"{side}_hip_flex_y", f"{side}_hip_flex_x"):
            assert abs(a["compliance_rad_per_nm"]) < 1e-6, name
    held = r[side]["validation"]
    assert held["after"]["rms"]["z_mm"] < min(1.0, 0.2 * held["before"]["rms"]["z_mm"])
    assert gap < 1e-4, gap
    doc = json.loads((tmp_path / "out" / "compliance.json").read_text())
    assert [a["name"] for a in doc["axes"] if a["kind"] == "joint_group"] == [
        n for n in comp if not n.startswith(f"{side}_hip_flex")
    ]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--model", "loaded", "--noise", "encoder:0.1"], "--model loaded chooses"),
        (["--model", "loaded", "--method", "lm"], "--model loaded chooses"),
        (["--model", "elastic", "--contact-force", "30"], "--contact-force applies"),
        (["--model", "loaded", "--contact-force", "-1"], "must be >= 0"),
    ],
)
def test_loaded_options_misused_exit_2_with_one_line(real_logs, tmp_path, capsys, extra, message):
    from planecal.cli import main

    out = tmp_path / "cal.urdf"
    argv = ["identify", "--chain", "left", "--train", str(real_logs / "left_train.csv")]
    assert main([*argv, "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not out.exists()
