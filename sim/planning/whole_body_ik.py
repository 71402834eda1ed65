"""Whole-body differential IK with both soles held: contact-frame, CoM and posture tasks.

One step solves a small equality-constrained least-squares problem on the velocity ``v`` (a
displacement over one step, integrated with ``pin.integrate``):

    min  sum_k ||W_k (J_k v - e_k)||^2 + w_p ||v_j - (q_ref - q)_j||^2 + sum_i mu_i v_i^2
    s.t. J_sole v = log6(T_sole^-1 T_sole*)   for both soles (hard)
         lower - q <= v_j <= upper - q        (joint limits, with a margin)

Only the joints of the ``active`` set move (both legs and the base always, so that the feet stay
put; torso and one arm by default); the others keep their angles. Joint limits are handled by an
active set that fixes the violating joints at their bound and solves again. The same step serves
two uses: Gauss-Newton iterations to a goal pose (`WholeBodyIK.solve`) and velocity-level
tracking of Cartesian admittance references (`WholeBodyIK.step`). The tasks one step stacks
live in `ik_tasks`.
"""

from __future__ import annotations

import contextlib

import numpy as np
import pinocchio as pin

from planecal.models import get_chain
from planecal.models.chains import classify_joint
from planecal.sim.planning.ik_tasks import IKTasks, contact_error
from planecal.sim.planning.kkt import bounded_kkt, clamped
from planecal.sim.planning.planning_model import PlanningModel
from planecal.sim.planning.projection import PROJECT_STEP_TOL_RAD, project_on_soles
from planecal.sim.planning.types import IKSolution, Task, WholeBodyIKConfig


class WholeBodyIK(IKTasks):
    """Differential IK on a `PlanningModel` with both soles fixed at the bench's standing pose.

    Args:
        robot: the planning model (nominal or calibrated).
        options: weights and limits.
        reference: project on the soles with the general step (`bounded_kkt` on the whole KKT
            system) instead of its diagonal form (`diagonal_kkt`): the same solution to
            rounding, ~1.5x slower; what the fast form is tested against.
    """

    def __init__(
        self,
        robot: PlanningModel,
        options: WholeBodyIKConfig | None = None,
        reference: bool = False,
    ):
        self.robot = robot
        self.reference = reference
        self.options = o = options or WholeBodyIKConfig()
        self.feet: list[tuple[int, pin.SE3]] = [
            (robot.frame_id(get_chain(s).foot_frame), pin.SE3(robot.bench.foot_in_world(s)))
            for s in ("left", "right")
        ]
        """(frame id, target) of each sole; the targets may be moved (`set_foot_target`)."""
        self.com_target_xy = np.mean([T.translation[:2] for _, T in self.feet], axis=0)
        n = robot.nv
        self._damping = np.full(n, o.damping)
        self._posture_w2 = np.zeros(n)
        self._lower = np.full(n, -np.inf)
        self._upper = np.full(n, np.inf)
        self._limit_lower, self._limit_upper = self._lower.copy(), self._upper.copy()
        for j in robot.joint_names:
            iv, iq = robot.idx_v(j), robot.idx_q(j)
            role, _, number = classify_joint(j)
            body = role in ("leg", "torso")
            self._damping[iv] += o.leg_damping if role == "leg" else 0.0
            self._posture_w2[iv] = (o.body_posture_weight if body else o.arm_posture_weight) ** 2
            self._lower[iv] = robot.lower[iq] + o.limit_margin_rad
            self._upper[iv] = robot.upper[iq] - o.limit_margin_rad
            self._limit_lower[iv], self._limit_upper[iv] = self._lower[iv], self._upper[iv]
            if role == "leg" and number == 4:
                self._lower[iv] = max(self._lower[iv], o.min_knee_rad)
            if role == "arm" and number == 4:
                self._upper[iv] = min(self._upper[iv], -o.min_elbow_rad)
            if role == "leg" and number in (1, 2):
                self._lower[iv] = max(self._lower[iv], -o.hip_twist_rad)
                self._upper[iv] = min(self._upper[iv], o.hip_twist_rad)
            if role == "arm" and number == 1:
                self._lower[iv] = max(self._lower[iv], -o.shoulder_yaw_rad)
                self._upper[iv] = min(self._upper[iv], o.shoulder_yaw_rad)
        self._damping[:6] += o.leg_damping
        self._com_box = np.asarray(o.com_box_m, dtype=float)
        self._q_of_v = np.r_[np.full(6, -1), [robot.idx_q(j) for j in robot.joint_names]]
        self._arm_v = {
            s: np.array([robot.idx_v(j) for j in get_chain(s).arm_joints])
            for s in ("left", "right")
        }
        self.last_scale = 1.0
        """Factor the last `step` was scaled down by to respect the step bound."""
        self._active_cache: dict[bytes, tuple] = {}
        self._leg_active = self.active_indices(
            "left", tuple(j for j in robot.joint_names if classify_joint(j).role == "leg")
        )
        """What `project` moves: the base and both legs."""

    @contextlib.contextmanager
    def admitting(self, q: np.ndarray, com_margin_m: float = 0.005):
        """Within the block, widen the IK's comfort bounds (knee and elbow flexion, hip twist,
        the CoM box) just enough to contain posture ``q``, never past the joint limits.

        The comfort bounds keep the IK's own goals away from self-collisions and singular
        limbs; a goal posture that comes from elsewhere (the candidate pool, checked for
        collisions and balance) may lie outside them, and its approach pose must not be refused
        for it.
        """
        r = self.robot
        saved = self._lower.copy(), self._upper.copy(), self._com_box.copy()
        for j in r.joint_names:
            iv, v = r.idx_v(j), q[r.idx_q(j)]
            lo, hi = r.lower[r.idx_q(j)], r.upper[r.idx_q(j)]
            self._lower[iv] = min(self._lower[iv], max(v, lo))
            self._upper[iv] = max(self._upper[iv], min(v, hi))
        pin.centerOfMass(r.model, r.data, q)
        offset = np.abs(r.data.com[0][:2] - self.com_target_xy) + com_margin_m
        self._com_box = np.maximum(self._com_box, offset)
        self._active_cache.clear()
        try:
            yield self
        finally:
            self._lower, self._upper, self._com_box = saved
            self._active_cache.clear()

    def set_foot_target(self, side: str, T_world_sole: pin.SE3) -> None:
        """Move where the IK holds one sole (default: the bench's standing placement)."""
        k = ("left", "right").index(get_chain(side).side)
        self.feet[k] = (self.feet[k][0], T_world_sole)

    def active_indices(self, side: str, joints: tuple[str, ...] | None = None) -> np.ndarray:
        """Velocity indices that move: base, both legs, torso and the ``side`` arm by default."""
        if joints is None:
            joints = tuple(
                j for j in self.robot.joint_names if classify_joint(j).role in ("leg", "torso")
            )
            joints += get_chain(side).arm_joints
        return np.unique(np.r_[np.arange(6), [self.robot.idx_v(j) for j in joints]])

    def step(
        self,
        q: np.ndarray,
        tasks: list[Task],
        active: np.ndarray,
        q_posture: np.ndarray | None = None,
        posture_weight: float | None = None,
        jacobians_ready: bool = False,
        max_step_rad: float | None = None,
        leg_damping: bool = True,
        hard: Task | None = None,
        max_foot_step: tuple[float, float] | None = None,
    ) -> np.ndarray:
        """One constrained least-squares step: the displacement ``v`` (nv,) to integrate.

        Args:
            q: current configuration (nq,).
            tasks: weighted tasks (contact frame, CoM, ...).
            active: velocity indices allowed to move (`active_indices`).
            q_posture: posture to pull towards (None: no pull, damping only).
            posture_weight: one weight [1/rad] for all joints instead of the options' ones.
            jacobians_ready: ``robot.forward(q, jacobians=True)`` was already called.
            max_step_rad: largest joint displacement [rad] (default: the options'); the whole
                step is scaled down to it, so the task direction is kept.
            leg_damping: add the options' leg damping (off for Gauss-Newton polishing, where
                it would only slow the convergence).
            hard: rows ``J v = e`` to meet exactly, like the soles (its weights are ignored).
            max_foot_step: largest sole correction ([m], [rad]) of the step (default: all).
        """
        r, o = self.robot, self.options
        if not jacobians_ready:
            r.forward(q, jacobians=True)
        A, b = self.foot_constraints(max_foot_step)
        if hard is not None:
            A, b = np.vstack((A, hard.J)), np.concatenate((b, hard.e))
        qa, joint, lower, upper, damp, w2_posture = self._active_data(active)
        err2 = sum(float(((t.w * t.e) ** 2).sum()) for t in tasks)
        damping = damp if leg_damping else np.full(len(active), o.damping)
        na = len(active)
        H = np.zeros((na, na))
        diagonal = H.reshape(-1)[:: na + 1]  # a view: np.diag / diag_indices cost ~10 us each
        diagonal[:] = damping + o.lm_damping * err2
        g = np.zeros(na)
        for t in tasks:
            Ja = t.J[:, active]
            Jw = Ja * (t.w**2)[:, None]
            H += Ja.T @ Jw
            g += Jw.T @ t.e
        if q_posture is not None:
            w2 = w2_posture if posture_weight is None else np.where(joint, posture_weight**2, 0.0)
            diagonal += w2
            g += w2 * pin.difference(r.model, q, q_posture)[active]
        lo, hi = lower.copy(), upper.copy()
        qj = q[qa[joint]]
        lo[joint] -= qj
        hi[joint] -= qj
        # a joint already outside its margin may only move back inside
        lo, hi = np.minimum(lo, 0.0), np.maximum(hi, 0.0)
        va = bounded_kkt(H, g, A[:, active], b, lo, hi)
        peak = np.abs(va[joint]).max()
        cap = o.max_step_rad if max_step_rad is None else max_step_rad
        self.last_scale = min(1.0, cap / peak) if peak > 0 else 1.0
        va *= self.last_scale
        v = np.zeros(r.nv)
        v[active] = va
        return v

    def _active_data(self, active: np.ndarray) -> tuple:
        """Per-active-set slices of the bounds, damping and posture weights (cached: the
        control loop uses the same few sets thousands of times)."""
        key = active.tobytes()
        data = self._active_cache.get(key)
        if data is None:
            qa = self._q_of_v[active]
            data = (
                qa,
                qa >= 0,
                self._lower[active],
                self._upper[active],
                self._damping[active],
                self._posture_w2[active],
            )
            self._active_cache[key] = data
        return data

    def solve(
        self,
        side: str,
        T_world_contact: np.ndarray,
        q_init: np.ndarray,
        max_iterations: int = 100,
        tol_m: float = 1e-7,
        tol_rad: float = 1e-6,
        with_com: bool = True,
        active: np.ndarray | None = None,
    ) -> IKSolution:
        """Gauss-Newton to a contact-frame pose (yaw as a preference), soles held.

        Convergence is on position and tilt (the plane equations and the target point); the
        yaw about the normal is only a preference, reported in `IKSolution.yaw_error_rad`.
        The CoM ground projection is kept in its box throughout (``with_com``); the first
        (shaping) iterations also pull the posture towards ``q_init``, the last ones polish the
        contact and the CoM without it. The arm's gravity torques are pushed under their
        bound all along (a soft task: it gives way where the target needs the torque).
        """
        r, o = self.robot, self.options
        fid = r.frame_id(get_chain(side).contact_frame)
        active = self.active_indices(side) if active is None else active
        target = pin.SE3(T_world_contact)
        q = q_init.copy()
        w = self.contact_weights()
        polish_from = max_iterations - o.polish_iterations
        it = 0
        for it in range(1, max_iterations + 1):
            shaping = it < polish_from
            torque = self.torque_task(q, side)
            r.forward(q, jacobians=True)
            e_full = contact_error(r.data.oMf[fid], target)
            e = clamped(e_full, o.max_task_step_m, o.max_task_step_rad)
            contact = self.frame_task(fid, e, w)
            com = [self.com_task(q)] if with_com else []
            err = max(np.abs(e_full[:5]).max(), np.abs(com[0].e).max() if with_com else 0.0)
            if not shaping and err < 1e-13:
                break
            if shaping:
                v = self.step(q, [contact, torque, *com], active, q_init, jacobians_ready=True)
            else:  # position and tilt exact; yaw, CoM and torques as well as they can be,
                # then (last iterations) nothing else, so that Gauss-Newton converges
                soft = (
                    [Task(contact.J[5:], contact.e[5:], contact.w[5:]), torque, *com]
                    if it < polish_from + o.polish_iterations // 2
                    else com
                )
                v = self.step(
                    q,
                    soft,
                    active,
                    None,
                    jacobians_ready=True,
                    leg_damping=False,
                    hard=Task(contact.J[:5], contact.e[:5], w[:5]),
                )
            q = pin.integrate(r.model, q, v)
            if shaping and (np.abs(v).max() < 1e-3 or it >= o.shaping_iterations):
                polish_from = it + 1
        sol = self.evaluate(side, T_world_contact, q)
        pin.centerOfMass(r.model, r.data, q)
        balanced = not with_com or np.abs(self.com_error(r.data.com[0][:2])).max() < 1e-4
        converged = (
            sol.position_error_m < tol_m
            and sol.tilt_error_rad < tol_rad
            and sol.foot_error_m < tol_m
            and balanced
            and not self.out_of_bounds(q)
        )
        return sol._replace(converged=converged, iterations=it)

    def project(
        self,
        q: np.ndarray,
        iterations: int = 20,
        start: np.ndarray | None = None,
        comfort: bool = True,
    ) -> np.ndarray:
        """The configuration nearest ``q`` (legs and base moving) with both soles in place,
        searched from ``start``'s base and legs (default: ``q``'s); ``comfort=False`` bounds
        the legs by their limits (less the margin) alone, not by the knee and hip comfort
        bounds (a motion between two comfortable postures may pass outside them)."""
        r = self.robot
        active = self._leg_active
        q0, q = q.copy(), q.copy()
        if start is not None:
            legs = self._q_of_v[active]
            q[legs[legs >= 0]] = start[legs[legs >= 0]]
            q[:7] = start[:7]
        with contextlib.nullcontext() if comfort else self._limits_only():
            if self.reference:
                for _ in range(iterations):
                    v = self.step(q, [], active, q0, posture_weight=1.0)
                    q = pin.integrate(r.model, q, v)
                    if np.abs(v).max() < PROJECT_STEP_TOL_RAD:
                        break
                return q
            return project_on_soles(self, q, q0, active, iterations)

    @contextlib.contextmanager
    def _limits_only(self):
        saved = self._lower, self._upper
        self._lower, self._upper = self._limit_lower, self._limit_upper
        self._active_cache.clear()
        try:
            yield
        finally:
            self._lower, self._upper = saved
            self._active_cache.clear()

    def sole_error(self, q: np.ndarray) -> float:
        """Largest error [m, rad] of the two soles at ``q`` against where they are held."""
        r = self.robot
        r.forward(q)
        return max(float(np.abs(contact_error(r.data.oMf[fid], Tf)).max()) for fid, Tf in self.feet)

    def out_of_bounds(self, q: np.ndarray) -> list[str]:
        """Joints outside the IK's bounds (limits less the margin, knee flexion)."""
        r = self.robot
        return [
            j
            for j in r.joint_names
            if classify_joint(j).role != "other"
            and not (
                self._lower[r.idx_v(j)] - 1e-9 <= q[r.idx_q(j)] <= self._upper[r.idx_v(j)] + 1e-9
            )
        ]

    def evaluate(self, side: str, T_world_contact: np.ndarray, q: np.ndarray) -> IKSolution:
        """Errors of configuration ``q`` against a contact target and the standing soles."""
        r = self.robot
        r.forward(q)
        T = r.data.oMf[r.frame_id(get_chain(side).contact_frame)].homogeneous
        e = contact_error(T, T_world_contact)
        foot = self.sole_error(q)
        z_t = T_world_contact[:3, 2]
        tilt = float(np.arctan2(np.linalg.norm(np.cross(T[:3, 2], z_t)), T[:3, 2] @ z_t))
        return IKSolution(
            q,
            False,
            float(np.linalg.norm(T[:3, 3] - T_world_contact[:3, 3])),
            tilt,
            float(abs(e[5])),
            float(foot),
            0,
        )
