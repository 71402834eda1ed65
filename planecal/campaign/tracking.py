"""Plan a posture for one chain model and hold it until the chain's encoders read the plan.

Validation compares models by what the robot really does with each: a posture "planned with a
model" puts that model's contact frame on its table, and it is only a fair test of the model if
the robot then holds exactly that posture (servo sag and the legs' closure would otherwise add
millimetres that no model is to blame for).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planecal.models import get_chain
from planecal.models.lie import tilt_error

if TYPE_CHECKING:
    from planecal.sim import PoseMeasurement

PLAN_TOLERANCE = (2e-6, 1e-5)
"""|z| [m] and |roll|, |pitch| [rad] of the model's contact frame at which a plan is done: 2 um
and 10 urad, about 1 % of the validation floors (0.1-0.2 mm, 0.01 deg). At 0.1 um the offsets
of some postures crept or cycled at 0.2-9 um, and 5 of the 15 failed validation postures of 15
campaigns were such plans, counted as unreachable."""
PLAN_FIXED_STEPS = 8
"""Offset steps whose solves all start from the pool posture (then: from the last solve)."""


def plan_with_chain(
    robot, chain_model, side: str, q_nom: np.ndarray, theta: np.ndarray, iterations: int = 16
) -> tuple[np.ndarray | None, str]:
    """Whole-body posture near ``q_nom`` whose contact frame is on the table for the chain
    model ``theta``: the nominal IK's target is offset in height and tilt until the model
    reads zero (the models differ by millimetres, so the offsets converge in a few steps).

    The first solve re-plans the nominal target on the controller's stance (which closes the
    legs elsewhere than the pool posture) before any offset: the pool posture's own reading
    made the first offset overshoot about twofold. The next `PLAN_FIXED_STEPS` solves start
    from ``q_nom``, so that the reading is a function of the offset alone (from the previous
    solve, the redundant posture drifted with each step and the offsets crept by ~10 % a
    step); the IK's posture can jump between two branches there (a 2-cycle of a few um), so
    the last steps continue from the last solve, on one branch.
    """
    T_goal = robot.planning.contact_pose(q_nom, side)
    offset = np.zeros(3)
    q, y = q_nom, np.zeros(3)
    for step in range(iterations):
        y = chain_model.measure(robot.planning.chain_vector(q, side), theta)[0]
        if abs(y[0]) < PLAN_TOLERANCE[0] and np.abs(y[1:]).max() < PLAN_TOLERANCE[1]:
            return q, "ok"
        if step > 0:
            offset -= y
        start = q_nom if step <= PLAN_FIXED_STEPS else q
        with robot.ik.admitting(q_nom):  # the nominal plan comes from the pool
            sol = robot.ik.solve(side, T_goal @ tilt_error(*offset), start)
        if not sol.converged:
            return None, f"nominal IK failed at a target offset {1e3 * offset[0]:.2f} mm"
        q = sol.q
    return None, f"the chain model still reads {1e3 * y[0]:.4f} mm after {iterations} steps"


class LoadedChain:
    """An elastic chain model (`planecal.calib.model.elastic`) used as a rigid one at the ankle
    wrench last measured: plans and predictions carry the deflection that load gives. Each hold
    of `hold_tracking` updates the wrench (`observe`), so a re-plan uses the posture's own load.

    Args:
        elastic: the side's `ElasticChainModel`.
        side: its chain.
        wrench: (6,) starting ankle wrench [N, N m] (the standing robot's).
    """

    def __init__(self, elastic, side: str, wrench: np.ndarray):
        self.elastic, self.side = elastic, side
        self.wrench = np.asarray(wrench, dtype=float).copy()

    def measure(self, Q: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The chain's plane measurements of ``Q`` [rad] at ``theta``, under the taken wrench."""
        Q = np.atleast_2d(Q)
        return self.elastic.measure(np.hstack([Q, np.tile(self.wrench, (len(Q), 1))]), theta)

    def observe(self, measurement) -> None:
        """Take the ankle wrench recorded by a hold (`planecal.sim.PoseMeasurement`)."""
        if measurement is not None and measurement.ankle_wrenches:
            self.wrench = np.asarray(measurement.ankle_wrenches[self.side], dtype=float).copy()


TRACKING_ITERATIONS = 6
"""Holds per validation posture: the first, then corrections (`hold_tracking`). Held postures
end at 0.2 mrad (median, 0.6 at most) after these six: none reaches the tolerance below."""
TRACKING_MAX_ITERATIONS = 12
"""Holds at most for a posture still beyond `TRACKING_LIMIT_RAD` after `TRACKING_ITERATIONS`
while its corrections converge: on `paper` seed 101 (then a seed nobody had tuned on) a left
posture at 1.01 mrad after six holds counted as not held; it holds after seven. On the fresh
seeds since (`quick` 110-119, `paper` 110-112) it rescued none (docs/results/playability.md)."""
TRACKING_TOLERANCE_RAD = 5e-5
"""Largest chain-joint tracking error [rad] at which the corrections stop."""
TRACKING_LIMIT_RAD = 1e-3
"""A hold whose chain joints stay further than this [rad] from the plan does not count (the
corrections stalled or diverged: a joint at its limit, the arm against the body). Good holds
track to 0.1-0.4 mrad; 1 mrad is about 1 mm at the hand."""


def hold_tracking(
    robot, chain_model, side: str, q_nom: np.ndarray, theta: np.ndarray, via: tuple = ()
):
    """Hold the posture planned for ``theta`` until the chain's encoders read the plan.

    The soles are fixed and the true legs do not close where the planning model's do: held as
    planned, the legs fight the floor and the chain's joints miss their references by
    millirad (millimetres at the hand). So, as a joint PID's integrator and the stance
    controller of a real robot would: after each hold the controller takes the other sole's
    target from the encoders (`SimRobot.track_closure`), re-plans, and adds the chain joints'
    remaining tracking error to their commands, until the encoders read the plan. The first
    hold goes through ``via`` (the certified motion's waypoints and durations).

    Returns:
        (the best-tracking PoseMeasurement, or a failed one, or None when planning failed;
        planning detail; holds; its max chain-joint error [rad])
    """
    from planecal import sim

    names = get_chain(side).joints
    q, detail = plan_with_chain(robot, chain_model, side, q_nom, theta)
    correction, holds = np.zeros(len(names)), 0
    best: tuple[PoseMeasurement | None, float] = (None, np.inf)
    for holds in range(1, TRACKING_MAX_ITERATIONS + 1):
        if q is None:
            return best[0], detail, holds - 1, best[1]
        q_cmd = q.copy()
        for n, c in zip(names, correction):
            q_cmd[robot.planning.idx_q(n)] += c
        m = sim.hold_posture(
            robot, q_cmd, table_collision=False, via=via if holds == 1 else ()
        )  # the first comes from the stance
        if m.ok and hasattr(chain_model, "observe"):  # an elastic model re-plans at this load
            chain_model.observe(m)
        if not m.ok:
            return (best[0] or m), m.detail, holds, best[1]
        assert m.q_chain is not None  # a good hold has recorded its chains
        e = robot.planning.chain_vector(q, side) - m.q_chain[side]
        err = float(np.abs(e).max())
        if err > 2 * best[1]:  # the corrections diverge (a joint at a limit or a stop)
            break
        if err < best[1]:
            best = (m, err)
        enough = holds >= TRACKING_ITERATIONS and best[1] <= TRACKING_LIMIT_RAD
        if err < TRACKING_TOLERANCE_RAD or enough or holds == TRACKING_MAX_ITERATIONS:
            break  # (no re-plan after the last hold: nothing would use it)
        if holds >= 2:  # the first correction is the closure's alone
            correction += e
        robot.track_closure(robot.encoders(), rate=1.0)
        q, detail = plan_with_chain(robot, chain_model, side, q_nom, theta)
    return best[0], detail, holds, best[1]
