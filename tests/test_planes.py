"""The multi-plane model: the table numbers unchanged, Jacobians, contacts on each plane, the
identifiability per plane set against a finite-difference reference, and `[bench] planes`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planecal import calib, models
from planecal.calib.model.identifiability import random_plane_contacts
from planecal.calib.model.plane_sets import (
    finite_difference_regressor,
    numerical_rank,
    plane_set_report,
)
from planecal.core.errors import PlanecalError, ScenarioError
from planecal.scenario import load_scenario

ROOT = Path(__file__).parents[1]
REFERENCE = ROOT / "tests" / "data" / "single_plane_reference.npz"
THREE = ROOT / "scenarios" / "three_planes.toml"
FRONT = models.BenchPlane("front", (0.78, 0.0, 0.95), (0.0, -90.0, 0.0), (0.5, 1.0))
LEFT = models.BenchPlane("left", (0.55, 0.62, 0.95), (90.0, 0.0, 0.0), (0.5, 0.5))


@pytest.fixture(scope="module")
def three(bench):
    """Both chains on the table, the front board and the left board."""
    return calib.build_model(bench, planes=(FRONT, LEFT))


@pytest.fixture(scope="module")
def three_contacts(three):
    return random_plane_contacts(three, 8, seed=2)


def test_single_plane_numbers_are_bit_identical_to_a6a8d7f():
    """The table model's measurements, Jacobians and base parameters equal, bit for bit, those
    written by scripts/single_plane_reference.py before the model knew several planes."""
    ref = np.load(REFERENCE)
    model = calib.build_model()
    post = calib.random_contact_postures(model, 6, seed=11)
    for s in model.space.chains:
        assert np.array_equal(post[s], ref[f"Q_{s}"])
    x = calib.GeometricErrors.sample(5).vector(model.space)
    assert np.array_equal(x, ref["x"])
    st = model.evaluate(post, x)
    for key in ("y", "J_x", "J_q"):
        assert np.array_equal(getattr(st, key), ref[key]), key
    base = calib.analyse(model, n_per_chain=40, seed=3)
    for key in ("independent", "A", "diag_r"):
        assert np.array_equal(getattr(base, key), ref[key]), key


def test_the_table_of_a_multi_plane_model_is_the_single_plane_model(model, three):
    """Plane 0 of the three-plane model measures exactly what the table model does, and its
    regressor is the table model's with zero columns for the walls' parameters."""
    post = calib.random_contact_postures(model, 5, seed=1)
    x1 = calib.GeometricErrors.sample(4).vector(model.space)
    x3 = calib.GeometricErrors.sample(4, planes=("front", "left")).vector(three.space)
    a, b = model.evaluate(post, x1), three.evaluate(post, x3)
    assert np.array_equal(a.y, b.y)
    cols = [three.space.index(n) for n in model.space.names]
    assert np.array_equal(a.J_x, b.J_x[:, cols])
    rest = np.setdiff1d(np.arange(three.space.size), cols)
    assert not b.J_x[:, rest].any()
    assert three.space.size == model.space.size + 12  # 3 per wall per chain


def test_jacobians_match_finite_differences_on_every_plane(three, three_contacts):
    """dy/dtheta and dy/dq of the three-plane model against central differences, at perturbed
    parameters and postures on every plane."""
    post, planes = three_contacts
    x = calib.GeometricErrors.sample(7, planes=("front", "left")).vector(three.space)
    J_x, J_q = three.evaluate(post, x, planes=planes).jacobians()
    fd = finite_difference_regressor(three, post, planes, x)
    assert np.abs(fd - J_x).max() < 1e-7 * np.abs(J_x).max()
    h = 1e-6
    for side, cm in three.chains.items():
        theta = x[three.space.chain_columns(side)]
        rows = three.evaluate(post, x, planes=planes).side == side
        for j in range(cm.nq):
            d = np.zeros(cm.nq)
            d[j] = h
            hi = cm.measure(post[side] + d, theta, planes[side])
            lo = cm.measure(post[side] - d, theta, planes[side])
            assert np.abs((hi - lo) / (2 * h) - J_q[rows][:, :, j]).max() < 1e-7


def test_a_contact_on_a_wall_puts_the_contact_frame_on_the_wall(three):
    """Postures projected onto plane k measure zero in it and hold the contact frame's z along
    that plane's normal in the world, its origin on the plane; a plane's z parameter shifts only
    the height measured in that plane, by -1 per metre."""
    bench = models.Bench()
    for k, plane in enumerate((None, FRONT, LEFT)):
        side = "left"
        cm = three.chains[side]
        Q = calib.contact_postures(cm, np.zeros(cm.ntheta), 4, seed=k, plane=k)
        T_plane = bench.table.plane_in_world() if plane is None else plane.plane_in_world()
        for q in Q:
            T = bench.foot_in_world(side) @ cm.foot_to_contact(q)
            assert np.allclose(T[:3, 2], T_plane[:3, 2], atol=1e-9)
            assert abs(T_plane[:3, 2] @ (T[:3, 3] - T_plane[:3, 3])) < 1e-9
            assert np.abs(cm.plane_to_contact(q, plane=k)[:3, 2] - [0, 0, 1]).max() < 1e-9
        J = cm.evaluate(Q, plane=k).jacobians()[1]
        for other in range(3):
            col = cm.plane_columns(other).start  # that plane's z
            expected = -1.0 if other == k else 0.0
            assert np.allclose(J[:, 0, col], expected, atol=1e-12)


def test_plane_contacts_are_nested_and_the_table_draws_unchanged(model, three):
    """random_plane_contacts: the table's postures are random_contact_postures's, and a model
    with one plane fewer has the same postures less the missing plane's."""
    post, planes = random_plane_contacts(three, 6, seed=5)
    table = calib.random_contact_postures(model, 6, seed=5)
    two = calib.build_model(planes=(FRONT,))
    post2, planes2 = random_plane_contacts(two, 6, seed=5)
    for s in ("left", "right"):
        assert np.array_equal(post[s][planes[s] == 0], table[s])
        assert np.array_equal(post[s][planes[s] < 2], post2[s])
        assert np.bincount(planes[s]).tolist() == [6, 6, 6]
    y = three.evaluate(post, planes=planes, jacobians=False).y
    assert np.abs(y).max() < 1e-12


@pytest.fixture(scope="module")
def plane_sets(bench):
    return plane_set_report(bench, (FRONT, LEFT), n_per_plane=35, seed=1)


def test_base_parameter_counts_equal_a_finite_difference_reference(plane_sets):
    """For the table, table + front board, table + front + left boards, per chain and for both
    chains: the pivoted-QR count on the analytic regressor equals the rank of a finite-difference
    regressor on the same contacts; each added plane adds its own 3 parameters per chain."""
    sets = plane_sets["sets"]
    assert [s["planes"] for s in sets] == [
        ["table"],
        ["table", "front"],
        ["table", "front", "left"],
    ]
    for k, entry in enumerate(sets):
        for label in ("left", "right", "combined"):
            r = entry[label]
            assert r["n_base"] == r["n_base_finite_differences"], (entry["planes"], label)
            assert r["n_base"] == len(r["base_parameters"])
            assert r["n_base"] + len(r["not_identifiable"]) == r["n_params"]
        assert entry["left"]["n_base"] == 58 + 3 * k  # the table's 58, +3 per plane
        assert entry["combined"]["n_base"] == 114 + 6 * k


def test_no_plane_set_sees_the_hand_pose_directions_the_table_misses(plane_sets):
    """The 11 per chain unidentified directions that move the hand's 6D pose (the foot
    placement, absorbed by the planes' poses; the contact point's slide and turn on any plane,
    and the contact depth with the planes' offsets) stay with every plane added, the robot's
    identifiable combinations stay as many, and the perfect-data 6D error floor does not
    rise."""
    for entry in plane_sets["sets"]:
        for label, n in (("left", 11), ("right", 11), ("combined", 22)):
            assert entry[label]["unseen_pose_directions"] == n
    for label in ("left", "right", "combined"):  # each plane buys its own 3 per chain, no more
        assert len({e[label]["n_base_robot"] for e in plane_sets["sets"]}) == 1
    floors = [e["left"]["perfect_data_pose6d"]["position_mm"] for e in plane_sets["sets"]]
    assert floors[-1] <= floors[0]
    assert min(floors) > 1.0  # well above the 1 mm target, whatever the planes


def test_numerical_rank_counts_what_it_should():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(50, 7)) @ rng.normal(size=(7, 12))
    assert numerical_rank(A) == 7
    assert numerical_rank(A + 1e-3 * rng.normal(size=A.shape)) == 12


# ---- [bench] planes ------------------------------------------------------------------------


def test_scenario_planes_reach_the_model():
    """scenarios/three_planes.toml: two boards beside the table, as the tests' planes; without a
    [bench] planes key a scenario is the table alone."""
    sc = load_scenario(THREE)
    assert sc.bench.further_planes() == (FRONT, LEFT)
    assert load_scenario(ROOT / "scenarios" / "default.toml").bench.further_planes() == ()
    n = FRONT.plane_in_world()[:3, 2]
    assert np.allclose(n, [-1, 0, 0]) and np.allclose(LEFT.plane_in_world()[:3, 2], [0, -1, 0])


@pytest.mark.parametrize(
    "planes, message",
    [
        ('[{ name = "table", center_m = [0.8, 0, 1] }]', "plane name 'table' is the table's"),
        ('[{ name = "w", center_m = [0.8, 0, 1], rpy_deg = [0, 90, 0] }]', "faces away"),
        ("[{ center_m = [0.8, 0, 1] }]", "'name' is required"),
        ('[{ name = "w", center_m = [0.8, 0] }]', "center_m must be a list of three values"),
        ('[{ name = "w", centre_m = [0.8, 0, 1] }]', "unknown key 'centre_m'; valid: name"),
        ('[{ name = "w", center_m = [9, 0, 1] }]', "each a number in \\[-3.0, 3.0\\]"),
        ('[{ name = "w", center_m = [0.8, 0, 1], size_m = [0, 1] }]', "size_m must be"),
        ("3", "planes must be a list of tables; got 3"),
        ("[3]", "planes\\[0\\] must be a table"),
        ('[{ name = "W", center_m = [0.8, 0, 1] }]', "must be a lower-case identifier"),
        (
            '[{ name = "w", center_m = [0.8, 0, 1] }, { name = "w", center_m = [0.7, 0, 1] }]',
            "planes must have distinct names; got w, w",
        ),
    ],
)
def test_bad_planes_are_one_line_naming_the_key(tmp_path, planes, message):
    p = tmp_path / "s.toml"
    p.write_text(f"[bench]\nplanes = {planes}\n")
    with pytest.raises(ScenarioError, match=message) as e:
        load_scenario(p)
    assert "\n" not in str(e.value) and str(p) in str(e.value)


def test_a_bench_plane_validates_itself():
    with pytest.raises(PlanecalError, match="faces away"):
        models.BenchPlane("back", (-0.5, 0.0, 1.0), (0.0, -90.0, 0.0))
    with pytest.raises(PlanecalError, match="distinct"):
        calib.build_model(planes=(FRONT, FRONT))


def test_the_study_and_campaign_refuse_planes_they_cannot_play_yet(tmp_path):
    from planecal.scenario import require_table_only

    with pytest.raises(ScenarioError, match="planes \\(front, left\\): a campaign on planes"):
        require_table_only(load_scenario(THREE))
    require_table_only(load_scenario(ROOT / "scenarios" / "quick.toml"))


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "planecal.cli", *args], capture_output=True, text=True, timeout=600
    )


def test_cli_identifiability_planes_json_and_bad_input(tmp_path):
    """`planecal identifiability --scenario --planes`: the nested sets in the order given, with
    the finite-difference count; an unknown plane or a set without the table is exit 2, one
    line; a campaign on the three-plane scenario is exit 2, one line."""
    p = _cli(
        "identifiability", "--scenario", str(THREE), "--planes", "table", "left",
        "--postures", "20", "--json", "--finite-differences",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    rep = json.loads(p.stdout)
    assert [s["planes"] for s in rep["sets"]] == [["table"], ["table", "left"]]
    assert [pl["name"] for pl in rep["planes"]] == ["table", "left"]
    for entry in rep["sets"]:
        assert entry["combined"]["n_base"] == entry["combined"]["n_base_finite_differences"]
    for args, message in (
        (("--scenario", str(THREE), "--planes", "table", "roof"), "valid: table, front, left"),
        (("--scenario", str(THREE), "--planes", "front"), "a plane set starts with 'table'"),
        (("--planes", "table", "front"), "valid: table"),
    ):
        p = _cli("identifiability", *args)
        assert p.returncode == 2 and message in p.stderr, p.stderr[-2000:]
        assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    p = _cli("campaign", str(THREE), "--out", str(tmp_path / "run"))
    assert p.returncode == 2 and "not built yet" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()
