"""A control episode on the simulated robot: the control tick and the Cartesian step.

Every tick commands a planning-model reference through the servos, advances the physics one
control period, reads encoders and the wrist F/T sensor, logs, and lets the monitor end the
episode (`Abort`) on a violated bound. Cartesian references (hand twists) become joint
references through the whole-body IK with both soles held.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planecal.models import TABLE_PLANE, get_chain
from planecal.sim.config import ContactConfig
from planecal.sim.control.contact_result import TimeSeries
from planecal.sim.control.monitor import Abort, Monitor
from planecal.sim.planning.support import inward_normals
from planecal.sim.planning.types import Task
from planecal.sim.robot.sim_robot import CLOSURE_RATE, SimRobot
from planecal.sim.robot.wrench import WrenchEstimator
from planecal.sim.vec import norm
from planecal.sim.world.ground_truth import normal_distance_m

TWIST_WEIGHTS = np.ones(6)
POSTURE_WEIGHT = 0.03
"""Posture pull [1/rad] of Cartesian free motions, against unit-weight hand errors [m]."""
FOOT_STEP = (2e-4, 1e-3)
"""Largest sole-target correction ([m], [rad]) per control tick in Cartesian motions."""
CLOSURE_TICKS = 4
"""Control ticks between two updates of the right-sole target from the encoders."""


class Episode:
    """One episode of one hand: the control tick, the Cartesian step, the log and the monitor.

    Args:
        robot: the simulated robot (its reference is where the episode starts).
        side: the hand.
        options: the knobs (control period, speeds, bounds).
    """

    def __init__(
        self,
        robot: SimRobot,
        side: str,
        options: ContactConfig | None = None,
        plane: str = TABLE_PLANE,
    ):
        self.robot, self.side = robot, get_chain(side).side
        self.plane = plane
        self.o = o = options or ContactConfig()
        self.scene = sc = robot.scene
        self.n_sub = max(1, int(round(o.control_period_s / sc.model.opt.timestep)))
        self.dt = self.n_sub * sc.model.opt.timestep
        self.ik = robot.ik
        self.active = self.ik.active_indices(side)
        self.fid = robot.planning.frame_id(get_chain(side).contact_frame)
        self.estimator = WrenchEstimator(robot.planning, side)
        self.monitor = Monitor(sc, side, o, robot.support_polygon(), plane)
        self.series = TimeSeries()
        self.wrench = np.zeros(6)
        self._fresh = True
        self._ticks = 0
        self._limit_ticks = 0  # consecutive ticks the IK could not move the hand (`twist_step`)
        self.phase = 0
        self.t0 = sc.data.time
        self.normal = robot.planning.bench.plane_in_world(plane)[:3, 2]
        g = robot.planning.bench.gripper
        self._triangle = g.fingertip_centers_in_contact()[:, :2]  # CCW
        self._triangle_normals = inward_normals(self._triangle)
        self._rho = g.fingertip_circle_m
        self._zmp_data = robot.planning.model.createData()

    # ---- one control tick ----------------------------------------------------------------

    def tick(self, q_ref: np.ndarray) -> None:
        """Command ``q_ref``, advance one control period, sense, log and check."""
        rb = self.robot
        rb.command(q_ref)
        for _ in range(self.n_sub):
            rb.step(1)
            self.monitor.sample_contacts()
        self.encoders = rb.encoders()
        self._ticks += 1
        if self._ticks % CLOSURE_TICKS == 0:
            rb.track_closure(self.encoders, 1.0 - (1.0 - CLOSURE_RATE) ** CLOSURE_TICKS)
        self.raw = rb.wrench(self.side)
        self.wrench_now = w = self.estimator.external(self.raw)
        a = min(1.0, self.dt / self.o.wrench_filter_s)
        self.wrench = w if self._fresh else self.wrench + a * (w - self.wrench)
        self._fresh = False
        self.monitor.check()
        m = self.monitor
        self.series.append(
            t_s=self.scene.data.time,
            phase=self.phase,
            force_n=w[:3],
            moment_nm=w[3:],
            normal_distance_m=normal_distance_m(self.scene, self.side, self.plane),
            true_force_n=m.period_force_n,
            n_touching=int(m.contacts.touching.sum()),
            encoders_rad=self.encoders,
        )
        if self.scene.data.time - self.t0 > self.o.timeout_s:
            raise Abort("timeout", f"{self.scene.data.time - self.t0:.1f} s > {self.o.timeout_s} s")

    def twist_step(
        self,
        twist_local: np.ndarray,
        weights: np.ndarray = TWIST_WEIGHTS,
        q_posture: np.ndarray | None = None,
        posture_weight: float = POSTURE_WEIGHT,
    ) -> np.ndarray:
        """Next reference moving the contact frame by ``twist_local`` (v, omega) [m/s, rad/s]
        for one period (and the rest of the body towards ``q_posture``, if given); raises
        joint_limit when the IK cannot follow."""
        rb, e = self.robot, twist_local * self.dt
        rb.planning.forward(rb.q_ref, jacobians=True)
        task = Task(
            pin.getFrameJacobian(rb.planning.model, rb.planning.data, self.fid, pin.LOCAL),
            e,
            weights,
        )
        com = self.ik.com_task(rb.q_ref)  # no pull inside its box: the base does not drift out
        # with a posture to follow, the hand motion is met exactly and the posture in its
        # null space; without, the hand is a weighted task (it gives way at the limits)
        hard = task if q_posture is not None else None
        soft = [com] if hard is not None else [task, com]
        v = self.ik.step(
            rb.q_ref,
            soft,
            self.active,
            q_posture,
            posture_weight,
            jacobians_ready=True,
            max_step_rad=self.o.max_joint_speed_rad_s * self.dt,
            max_foot_step=FOOT_STEP,
            hard=hard,
        )
        e_scaled = self.ik.last_scale * e  # a speed-bounded step still goes the right way
        miss = weights * (task.J @ v - e_scaled)
        if norm(miss) > 0.5 * norm(weights * e_scaled) + 1e-6:
            self._limit_ticks += 1
            if self._limit_ticks > self.o.n_aligned_samples:
                at = self.ik.out_of_bounds(pin.integrate(rb.planning.model, rb.q_ref, v))
                raise Abort(
                    "joint_limit",
                    f"the IK cannot move the hand (joints at bounds: "
                    f"{', '.join(at) or 'none, singular'})",
                )
        else:
            self._limit_ticks = 0
        return pin.integrate(rb.planning.model, rb.q_ref, v)

    def height_above(self, p_goal: np.ndarray) -> float:
        """Nominal height [m] of the contact frame above the goal, along the contact plane's normal
        (planning data at the current reference)."""
        p = self.robot.planning.data.oMf[self.fid].translation
        return float(self.normal @ (p - p_goal))
