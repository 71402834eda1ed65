"""The fast motion certificate against its reference: it refuses every motion the reference
(`MotionPlanner(dense=True)`: every pair's distance exact at every sample, the general IK step
for the sole projections) refuses, on paper-pool attempts, and its diagonal KKT solve is the
general one's."""

import dataclasses

import numpy as np
import pytest

from planecal.models import Bench
from planecal.scenario import load_scenario
from planecal.sim import ContactConfig, ContactMotion, MotionPlanner, PlanningModel
from planecal.sim.candidates.attempt import CandidateSampler
from planecal.sim.planning.collision import CollisionScene
from planecal.sim.planning.kkt import bounded_kkt, diagonal_kkt

ATTEMPTS = (
    ("left", 3, 4),
    ("left", 10, 3),
    ("left", 9, 1),
    ("right", 0, 3),
    ("right", 3, 1),
    ("left", 0, 3),
    ("left", 0, 2),
    ("left", 3, 3),
)
"""Paper-pool attempts (chain, target, index) that pass the posture checks: on the paper seed
the reference refuses six of them (two collisions, balance, torque, joint limit, unreachable)
and certifies two (one straight, one arms first)."""


@pytest.fixture(scope="module")
def paper_goals():
    cfg = load_scenario("scenarios/paper.toml").candidates
    bench = Bench()
    sampler = CandidateSampler(bench, dataclasses.replace(cfg.attempt_settings(), motion=None))
    goals = []
    for chain, target, index in ATTEMPTS:
        xy = cfg.chain_targets(chain, bench)[target]
        a = sampler.attempt(chain, target, xy, index, cfg.seed)
        assert a.accepted, (chain, target, index, a.outcome)
        goals.append((chain, np.r_[a.base_pose, a.q]))
    planners = {
        dense: MotionPlanner(
            PlanningModel(bench=bench),
            ContactConfig(),
            CollisionScene(bench),
            cfg.motion_limits(),
            dense=dense,
        )
        for dense in (False, True)
    }
    return goals, planners


def test_the_fast_certificate_refuses_what_the_reference_refuses(paper_goals):
    """Refused by the reference -> refused by the fast one, for the same reason; certified by
    both -> the same route, durations and waypoints (to rounding)."""
    goals, planners = paper_goals
    reasons = []
    for chain, q in goals:
        ref, fast = (planners[dense].plan(chain, q) for dense in (True, False))
        ref_check = ref.check if isinstance(ref, ContactMotion) else ref
        fast_check = fast.check if isinstance(fast, ContactMotion) else fast
        reasons.append(ref_check.reason)
        if not ref_check.ok:
            assert not fast_check.ok, (chain, ref_check)
        assert (fast_check.ok, fast_check.reason, fast_check.route) == (
            ref_check.ok,
            ref_check.reason,
            ref_check.route,
        )
        if isinstance(ref, ContactMotion):
            assert isinstance(fast, ContactMotion)
            np.testing.assert_allclose(fast.durations_s, ref.durations_s, rtol=1e-12)
            for a, b in zip(fast.waypoints, ref.waypoints, strict=True):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
            assert abs(fast_check.clearance_min_m - ref_check.clearance_min_m) < 1e-9
            assert abs(fast_check.cop_margin_min_m - ref_check.cop_margin_min_m) < 1e-9
    # the sample holds what it is meant to: certified motions and refusals of each check
    assert reasons.count("ok") >= 2
    assert reasons.count("motion_collision") >= 1
    assert {"motion_balance", "motion_torque", "motion_joint_limit"} <= set(reasons)


def test_the_diagonal_kkt_solve_is_the_general_one():
    """Random problems shaped like the sole projection (the base's 6 velocities unbounded, each
    sole's 6 rows on the base and its leg's 6 bounded joints, bounds that bind): the
    Schur-complement solve equals `bounded_kkt` on ``diag(h)``, clamped bounds included, while
    the soles' rows keep full rank (at most 6 joints at a bound)."""
    rng = np.random.default_rng(5)
    clamped = 0
    for _ in range(200):
        h = np.r_[np.full(6, 0.010001), np.full(12, 1.010001)] * rng.uniform(0.5, 2.0, 18)
        A = np.zeros((12, 18))  # each sole: the base and its own leg
        A[:, :6] = rng.normal(size=(12, 6))
        A[:6, 6:12], A[6:, 12:] = rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
        b, g = 0.05 * rng.normal(size=12), 0.05 * rng.normal(size=18)
        lo = np.r_[np.full(6, -np.inf), -rng.uniform(0.005, 0.2, 12)]  # the base is unbounded
        hi = np.r_[np.full(6, np.inf), rng.uniform(0.005, 0.2, 12)]
        ref = bounded_kkt(np.diag(h), g, A, b, lo, hi)
        at_bound = int(np.sum(np.isclose(ref, lo) | np.isclose(ref, hi)))
        if at_bound > 6:  # rank-deficient: both solve a 1e-10-regularised penalty, ill-posed
            continue
        np.testing.assert_allclose(diagonal_kkt(h, g, A, b, lo, hi), ref, rtol=1e-9, atol=1e-12)
        clamped += at_bound > 0
    assert clamped > 50  # the active-set passes were exercised
