"""Free motions of an episode: the hand lifted clear, carried to the transfer pose, settled.

The hand rises straight up to the transfer height, then goes to the transfer pose: in joint
space when the nominal path stays high above the goal and within the torque limits (the arm
swings between collision-free postures and ends on the goal's IK branch), else along a straight
min-jerk line, the body pulled towards the planned posture in the null space of the hand.
Durations bound joint, body and hand speeds and the CoM acceleration (balance).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planecal.sim.control.episode import Episode
from planecal.sim.control.zmp import cop_limited_duration, min_jerk, planned_path

LIFT_WEIGHTS = np.array([1.0, 1.0, 1.0, 0.05, 0.05, 0.05])
"""Lifting keeps the orientation only loosely (the wrist may reach a limit on the way up)."""
WAYPOINT_S = 0.05
"""Spacing [s] of the sole-projected waypoints of joint-space motions."""
POSTURE_RATE = 3.0
"""Rate [1/s] at which the posture pull of Cartesian motions closes the gap to the plan."""
JOINT_PATH_CLEARANCE = 1.0
"""Fraction of the approach height that a joint-space transfer keeps the hand above the goal."""
JOINT_PATH_TORQUE_RATIO = 0.9
"""Largest torso or arm gravity torque (fraction of the effort limit) on a joint-space
transfer."""


class FreeMotionEpisode(Episode):
    """An episode that can move the hand freely (no contact expected)."""

    def lift(self, p_goal: np.ndarray, height_m: float) -> None:
        """Raise the hand straight up (world normal, orientation loosely kept) until it is
        ``height_m`` above the goal height, so that the move that follows starts above the
        table top."""
        o = self.o
        self.robot.planning.forward(self.robot.q_ref)
        while self.height_above(p_goal) < height_m:
            R = self.robot.planning.data.oMf[self.fid].rotation
            self.tick(self.twist_step(np.r_[R.T @ (o.lift_speed_m_s * self.normal), 0, 0, 0],
                                      LIFT_WEIGHTS))

    def move_duration(self, q_target: np.ndarray, span_m: float = 0.0,
                      span_rad: float = 0.0) -> float:
        """Duration [s] of a min-jerk free motion to ``q_target``: bounded joint speeds (the
        legs and the torso pitch, which carry the CoM, slower), bounded hand speeds, and slow
        enough that the planned motion's centre of pressure (inertia and angular momentum
        included, `planecal.sim.control.zmp`) stays within ``max_cop_shift_m`` of the static one
        and inside
        the feet."""
        rb, o = self.robot, self.o
        model = rb.planning.model
        dq = np.abs(pin.difference(model, rb.q_ref, q_target))
        t_kin = max(o.min_free_duration_s, 1.875 * dq[6:].max() / o.free_speed_rad_s,
                    1.875 * dq[self._body_v].max() / o.body_speed_rad_s,
                    1.875 * span_m / o.hand_speed_m_s, 1.875 * span_rad / o.hand_speed_rad_s)
        path = planned_path(model, lambda q: self.ik.project(q, iterations=3), rb.q_ref,
                            q_target)
        return cop_limited_duration(model, self._zmp_data, path, o.max_cop_shift_m, t_kin,
                                    rb.support_polygon())

    def cartesian_move(self, q_target: np.ndarray) -> None:
        """Free motion of the hand along a straight line (min-jerk) to its pose at
        ``q_target``, the body pulled towards that posture: unlike a joint-space path, the
        hand cannot dip into the table on the way."""
        rb = self.robot
        model = rb.planning.model
        T_start = pin.SE3(rb.planning.contact_pose(rb.q_ref, self.side))
        T_goal = pin.SE3(rb.planning.contact_pose(q_target, self.side))
        d = pin.log6(T_start.actInv(T_goal)).vector
        duration = self.move_duration(q_target, float(np.linalg.norm(d[:3])),
                                      float(np.linalg.norm(d[3:])))
        t = 0.0
        while t < duration:
            t = min(t + self.dt, duration)
            T_des = T_start * pin.exp6(min_jerk(t / duration) * d)
            rb.planning.forward(rb.q_ref)
            e = pin.log6(rb.planning.data.oMf[self.fid].actInv(T_des)).vector
            q_pull = pin.interpolate(model, rb.q_ref, q_target, min(1.0, POSTURE_RATE * self.dt))
            self.tick(self.twist_step(e / self.dt, q_posture=q_pull))

    def joint_move(self, q_target: np.ndarray) -> None:
        """Min-jerk joint interpolation to ``q_target``, projected on the held soles.

        The projection (legs and base re-solved so that both soles stay put) is done at
        waypoints `WAYPOINT_S` apart; between them the reference is interpolated linearly,
        which misses the sole constraint by second-order terms only (micrometres).
        """
        rb = self.robot
        model = rb.planning.model
        q_start = rb.q_ref.copy()
        duration = self.move_duration(q_target)
        n_way = max(1, int(np.ceil(duration / WAYPOINT_S)))
        times = np.linspace(0.0, duration, n_way + 1)
        way = [q_start]
        for t in times[1:]:
            q = pin.interpolate(model, q_start, q_target, min_jerk(t / duration))
            way.append(self.ik.project(q, iterations=3))
        t, k = 0.0, 0
        while t < duration:
            t = min(t + self.dt, duration)
            while times[k + 1] < t:
                k += 1
            u = (t - times[k]) / (times[k + 1] - times[k])
            self.tick(pin.interpolate(model, way[k], way[k + 1], u))

    def _upper_torque_ratio(self, q: np.ndarray) -> float:
        """Largest gravity torque of the torso's and the hand's arm joints at ``q``, as a
        fraction of the effort limits (the servo's feed-forward, planning model)."""
        servo = self.robot.servo
        names = self.scene.joint_names
        idx = [i for i, n in enumerate(names)
               if n.startswith(("torso_", f"arm_{self.side}_"))]
        return float(np.abs(servo.gravity_torques(q)[idx] / servo.effort_n_m[idx]).max())

    def transfer(self, q_transfer: np.ndarray, p_goal: np.ndarray) -> None:
        """Free motion from the lifted hand to the transfer posture: in joint space when the
        nominal joint path keeps the hand `JOINT_PATH_CLEARANCE` of the approach height above
        the goal and the torso's and arm's gravity torques under `JOINT_PATH_TORQUE_RATIO` of
        their limits all along (a saturated joint sags onto the table). The arm then swings from
        one collision-free posture to the other, where a straight hand line drags the elbow
        through the body; else the hand follows a straight line (`cartesian_move`)."""
        rb = self.robot
        floor = JOINT_PATH_CLEARANCE * self.o.approach_height_m
        path = [pin.interpolate(rb.planning.model, rb.q_ref, q_transfer, s)
                for s in np.linspace(0.0, 1.0, 21)]
        height = min(self.normal @ (rb.planning.contact_pose(q, self.side)[:3, 3] - p_goal)
                     for q in path)
        torque = max(self._upper_torque_ratio(q) for q in path)
        if height >= floor and torque <= JOINT_PATH_TORQUE_RATIO:
            self.joint_move(q_transfer)
        else:
            self.cartesian_move(q_transfer)

    def settle_and_tare(self) -> None:
        """Hold the reference until the F/T reading is steady over a window (or the longest
        settle), then tare the external-wrench estimate on that window's mean. A short window
        would take a slow sway of the body for rest and bias the tare by newtons."""
        o = self.o
        q = self.robot.q_ref.copy()
        n = max(2, int(round(o.steady_window_s / self.dt)))
        raws: list[np.ndarray] = []
        t = 0.0
        while True:
            self.tick(q)
            t += self.dt
            raws = (raws + [self.raw])[-n:]
            spread = np.ptp(np.array(raws)[:, :3], axis=0).max() if len(raws) == n else np.inf
            if (t >= o.approach_settle_s and spread < o.steady_force_n) or t >= o.max_settle_s:
                break
        self.estimator.tare(np.mean(raws, axis=0))
        self.wrench, self._fresh = np.zeros(6), True
