"""Contacts on the bench's further planes (issue 28): candidate postures on the boards of
`scenarios/three_planes.toml` (real IPOPT), the certificate's centre of pressure under a
horizontal push, and a board contact played in MuJoCo along the board's normal."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from planecal import sim
from planecal.calib.design.pool import KEYS, Pool, load_pool, save_pool
from planecal.campaign.results import ContactRecord
from planecal.core.errors import DataError
from planecal.models import TABLE_PLANE, Bench
from planecal.models.geometric_errors import GeometricErrors
from planecal.scenario import load_scenario
from planecal.sim.candidates import CandidatesConfig, generate_pool, pool_key
from planecal.sim.control.contact_result import PHASES
from planecal.sim.planning.collision import CollisionScene
from planecal.sim.planning.support import polygon_margin_m

THREE = Path(__file__).parents[1] / "scenarios" / "three_planes.toml"


@pytest.fixture(scope="module")
def three():
    """A small pool of the left chain on the three planes: 2 targets on the table, 2 on each
    board (the scenario's certificate and margins)."""
    sc = load_scenario(THREE)
    cfg = dataclasses.replace(
        sc.candidates,
        per_chain=12,
        chains=("left",),
        target_grid=(1, 2),
        plane_target_grid=(1, 2),
    )
    bench = sc.bench.bench()
    pool, stats = generate_pool(cfg, bench, workers=1, progress=False)
    return sc, cfg, bench, pool, stats


def _goal(planning: sim.PlanningModel, pool: Pool, row: int) -> np.ndarray:
    return planning.configuration(
        dict(zip(pool.joint_names.tolist(), pool.q[row])), pool.base_pose[row]
    )


def test_the_pool_draws_targets_on_every_plane(three):
    """Each board's grid inside its margin, labelled with its plane; every candidate's nominal
    contact frame lies on its own plane at its target (z along the plane's normal), both soles
    at their standing placements, the CoM inside the support polygon by the margin."""
    _, cfg, bench, pool, stats = three
    assert pool.target_plane is not None
    assert pool.target_plane.tolist() == ["table"] * 2 + ["front"] * 2 + ["left"] * 2
    assert pool.plane_names == ("table", "front", "left")
    for t, plane in enumerate(pool.target_plane.tolist()):
        if plane != TABLE_PLANE:
            half = np.array(bench.plane(plane).size_m) / 2 - cfg.target_margin_m
            assert np.all(np.abs(pool.targets[t]) <= half + 1e-12)
    per_plane = stats["per_plane"]
    assert set(per_plane) == {"table", "front", "left"}
    assert per_plane["front"]["left"]["in_pool"] >= 1, per_plane
    assert sum(d["left"]["in_pool"] for d in per_plane.values()) == len(pool)
    planes = pool.row_planes()
    planning = sim.PlanningModel(bench=bench)
    for r in range(len(pool)):
        q = _goal(planning, pool, r)
        P = bench.plane_in_world(str(planes[r]))
        T = np.linalg.inv(P) @ planning.contact_pose(q, "left")
        assert np.abs(T[:2, 3] - pool.targets[pool.target[r]]).max() < 1e-7
        assert abs(T[2, 3]) < 1e-8 and T[2, 2] > 1 - 1e-9
        for side in ("left", "right"):
            F = planning.frame_pose(q, f"{side}_sole_link")
            assert np.abs(F - bench.foot_in_world(side)).max() < 1e-7
        assert pool.com_margin_m[r] >= cfg.com_margin_m - 1e-9


def test_a_pool_on_several_planes_keeps_its_labels_and_a_table_pool_its_file(three, tmp_path):
    _, _, _, pool, _ = three
    back = load_pool(save_pool(tmp_path / "three.npz", pool))
    assert back.target_plane is not None
    assert np.array_equal(back.target_plane, pool.target_plane)
    assert np.array_equal(back.row_planes(), pool.row_planes())
    table = dataclasses.replace(pool, target_plane=None)
    with np.load(save_pool(tmp_path / "table.npz", table)) as z:
        assert set(z.files) == {*KEYS, "format_version"}
    assert set(load_pool(tmp_path / "table.npz").row_planes().tolist()) == {TABLE_PLANE}
    with pytest.raises(DataError, match="target_plane holds 'Front'"):
        dataclasses.replace(pool, target_plane=np.array(["table"] * 5 + ["Front"]))


def test_a_table_only_pool_key_holds_nothing_of_the_planes(three):
    """The planes and a board grid other than the default enter the key; a table-only bench
    and the default grid leave the key document as it was before planes existed."""
    _, _, bench, _, _ = three
    cfg = CandidatesConfig(per_chain=4)
    assert "plane_target_grid" not in cfg.to_json_dict()
    assert dataclasses.replace(cfg, plane_target_grid=(2, 2)).to_json_dict()[
        "plane_target_grid"
    ] == [2, 2]
    assert pool_key(cfg, bench) != pool_key(cfg, Bench())
    assert pool_key(dataclasses.replace(cfg, plane_target_grid=(2, 2)), Bench()) != pool_key(
        cfg, Bench()
    )


def test_the_goal_centre_of_pressure_takes_the_push_along_the_board_normal(three):
    """At a front-board goal the board pushes the hand along -x: the feet's centre of pressure
    is the CoM's ground projection moved by h f_xy / (M g) (h the contact point's height), not
    where a table push (vertical) would leave it."""
    sc, cfg, bench, pool, _ = three
    rows = np.flatnonzero(pool.row_planes() == "front")
    planning = sim.PlanningModel(bench=bench)
    o = sim.ContactConfig()
    planner = sim.MotionPlanner(planning, o, CollisionScene(bench), cfg.motion_limits())
    support = planner.support
    model, data = planning.model, planning.model.createData()
    for r in rows:
        q = _goal(planning, pool, r)
        com = pin.centerOfMass(model, data, q)
        weight = pin.computeTotalMass(model) * np.linalg.norm(model.gravity.linear)
        p = planning.contact_pose(q, "left")[:3, 3]
        f = o.target_force_n * bench.plane_in_world("front")[:3, 2]
        expected = com[:2] + p[2] * f[:2] / weight
        assert np.linalg.norm(expected - com[:2]) == pytest.approx(
            o.target_force_n * p[2] / weight, rel=1e-12
        )
        worst = {"cop": np.inf}
        planner._goal_cop_fault(q, "left", worst, "front")
        assert worst["cop"] == pytest.approx(polygon_margin_m(support, expected), abs=1e-9)
        worst_table = {"cop": np.inf}
        planner._goal_cop_fault(q, "left", worst_table, TABLE_PLANE)
        assert abs(worst_table["cop"] - worst["cop"]) > 1e-3


def test_a_board_contact_ends_three_point_on_the_board(three):
    """A pool posture on the front board played in MuJoCo (seeded robot, table and board
    errors): the hand descends along the board's normal and ends on three fingertips on the
    board, the wrist F/T normal force within the tolerance of the target, the tangential force
    small, the true contact frame on the true board plane within 0.5 mm and 0.05 deg."""
    _, cfg, bench, pool, _ = three
    truth = GeometricErrors.sample(3, planes=[p.name for p in bench.planes])
    scene = sim.build_scene(truth, bench)
    robot = sim.SimRobot(scene)
    robot.stand()
    o = sim.ContactConfig()
    row = int(np.flatnonzero(pool.row_planes() == "front")[0])
    goal = _goal(robot.planning, pool, row)
    r = sim.play_contact(robot, "left", goal, limits=cfg.motion_limits(), plane="front")
    assert r.success, r.detail
    t = r.truth
    assert t.three_point and np.all(t.fingertip_force_n > 0.5)
    assert abs(t.z_m) < 5e-4 and np.degrees(t.tilt_rad) < 0.05
    f = r.wrench_mean[:3]
    assert abs(f[2] - o.target_force_n) < o.force_tolerance_n
    assert np.hypot(f[0], f[1]) < 0.15 * f[2]
    assert abs(t.fingertip_force_n.sum() - f[2]) < 1.5
    # the logged distance is to the true board: on it while recording, three fingertips on it
    s = r.series
    recording = s.phase == PHASES.index("record")
    assert recording.any() and np.abs(s.normal_distance_m[recording]).max() < 1e-3
    assert np.all(s.n_touching[recording] == 3)
    # labelled with its plane in the campaign's record; a table contact's record is as before
    record = ContactRecord.from_json_dict({"row": row, **r.to_json_dict()})
    assert record.plane == "front" and record.to_json_dict()["plane"] == "front"
    bad = goal.copy()
    bad[robot.planning.idx_q("arm_left_4_joint")] = 1.0  # beyond its limit at 0: not played
    table = sim.play_contact(robot, "left", bad)
    assert table.reason == "joint_limit" and table.plane == TABLE_PLANE
    assert "plane" not in table.to_json_dict()
    assert sim.play_contact(robot, "left", bad, plane="front").to_json_dict()["plane"] == "front"
    assert ContactRecord.from_json_dict({"row": row, **table.to_json_dict()}).plane == "table"
