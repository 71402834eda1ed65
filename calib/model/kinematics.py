"""The plane-contact measurement model of one chain, as a CasADi graph.

``y = f(q, theta)``: height [m], roll and pitch [rad] of the contact frame in the table-plane
frame, zero at a true 3-point contact. ``q`` holds the 15 chain joints in chain order (foot ->
hand, `planecal.models.Chain.joints`); ``theta`` the 108 chain parameters (`chain_parameter_names`).
On a bench of several planes each posture touches one of them: ``y`` is then the contact frame
in that plane's frame, and ``theta`` holds three more parameters per further plane (its z, roll
and pitch in its own frame, `plane_parameter_names`); the contact frame is one per hand.

The graph is built from Pinocchio's joint placements (the PyPI ``pin`` has no
``pinocchio.casadi``), so the nominal model is exactly the URDF's. Jacobians in q and theta come
from CasADi's automatic differentiation and are evaluated in batch with ``Function.map``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import NamedTuple

import casadi as ca
import numpy as np
import pinocchio as pin

from planecal.core.errors import PlanecalError
from planecal.models import TABLE_PLANE, Chain, get_chain, load_pinocchio_model
from planecal.models.lie import ca_rot_axis, ca_so3_exp, ca_z_roll_pitch, inverse, tilt_error
from planecal.models.parameters import chain_parameter_names, plane_parameter_names
from planecal.models.tree import joint_step, revolute_axis

_MAX_BATCH = 4096  # postures per mapped call
_THREADS = max(1, min(4, os.cpu_count() or 1))


class Evaluation(NamedTuple):
    """Batch evaluation of the model over N postures."""

    y: np.ndarray
    """(N, 3) height [m], roll [rad], pitch [rad] of the contact frame in the plane frame."""
    dy_dq: np.ndarray | None
    """(N, 3, 15) Jacobian in the chain joints."""
    dy_dtheta: np.ndarray | None
    """(N, 3, 108) Jacobian in the chain parameters (the regressor)."""

    def jacobians(self) -> tuple[np.ndarray, np.ndarray]:
        """``(dy_dq, dy_dtheta)`` of an evaluation with ``jacobians=True``.

        Raises:
            PlanecalError: the evaluation was made without them.
        """
        if self.dy_dq is None or self.dy_dtheta is None:
            raise PlanecalError("this evaluation was made without jacobians")
        return self.dy_dq, self.dy_dtheta


def urdf_origin(model: pin.Model, urdf_joint: str) -> np.ndarray:
    """4x4 URDF ``<origin>`` of a revolute or fixed joint, read from a Pinocchio model."""
    if model.existJointName(urdf_joint):
        return model.jointPlacements[model.getJointId(urdf_joint)].homogeneous
    if model.existFrame(urdf_joint):
        f = model.frames[model.getFrameId(urdf_joint)]
        if f.type == pin.FrameType.FIXED_JOINT:
            parent = model.frames[f.parentFrame]
            return (parent.placement.inverse() * f.placement).homogeneous
    raise PlanecalError(f"the URDF has no joint {urdf_joint!r} needed by the calibration chains")


class ChainModel:
    """CasADi measurement model of one chain around a nominal robot, plane and contact frame.

    Args:
        side: "left" or "right".
        plane_in_foot: nominal 4x4 pose of the table-plane frame (z up, out of the table) in the
            chain's foot (sole) frame.
        contact_in_tool: nominal 4x4 pose of the contact frame in ``wrist_<side>_ft_tool_link``
            (z along the plane normal, away from the table, at contact).
        model: Pinocchio model whose placements are the nominal ones (default: nominal TALOS).
        more_planes: further planes of the bench, name -> nominal 4x4 pose of its plane frame
            (z out of its contact face) in the foot frame; plane 0 is the table, these follow
            in order (default: none, the single-plane model).
    """

    def __init__(
        self,
        side: str,
        plane_in_foot: np.ndarray,
        contact_in_tool: np.ndarray,
        model: pin.Model | None = None,
        more_planes: Mapping[str, np.ndarray] | None = None,
    ):
        self.chain: Chain = get_chain(side)
        self.model = model if model is not None else load_pinocchio_model()
        self.plane_in_foot = _checked_transform(plane_in_foot, "plane_in_foot")
        self.contact_in_tool = _checked_transform(contact_in_tool, "contact_in_tool")
        more = dict(more_planes or {})
        if TABLE_PLANE in more:
            raise PlanecalError(
                f"plane {TABLE_PLANE!r} is plane 0 (plane_in_foot), not a further one"
            )
        self.planes_in_foot = {TABLE_PLANE: self.plane_in_foot}
        self.planes_in_foot.update(
            {n: _checked_transform(T, f"plane {n!r} in foot") for n, T in more.items()}
        )
        self.parameter_names = chain_parameter_names(side) + plane_parameter_names(
            side, tuple(self.planes_in_foot)[1:]
        )
        self.joint_names = self.chain.joints
        self._maps: dict[tuple[int, bool, int], ca.Function] = {}
        self._more_functions: dict[int, tuple[ca.Function, ca.Function]] = {}
        self._build()

    @property
    def plane_names(self) -> tuple[str, ...]:
        """The planes a posture may touch, by index: the table first."""
        return tuple(self.planes_in_foot)

    @property
    def extra_parameter_names(self) -> tuple[str, ...]:
        """Parameters beyond the 108: the z, roll, pitch of each further plane."""
        return plane_parameter_names(self.chain.side, tuple(self.planes_in_foot)[1:])

    def plane_index(self, plane: int | str) -> int:
        """Index into `plane_names` of a plane given by index or name (PlanecalError if none)."""
        names = self.plane_names
        if isinstance(plane, str):
            if plane not in names:
                raise PlanecalError(f"unknown plane {plane!r}; valid: {', '.join(names)}")
            return names.index(plane)
        k = int(plane)
        if not 0 <= k < len(names):
            raise PlanecalError(f"plane index {k} out of range; valid: 0..{len(names) - 1}")
        return k

    def plane_columns(self, plane: int | str) -> slice:
        """Where plane ``plane``'s z, roll, pitch sit in theta."""
        k = self.plane_index(plane)
        return slice(105, 108) if k == 0 else slice(105 + 3 * k, 108 + 3 * k)

    @property
    def nq(self) -> int:
        """Inputs per posture: the 15 chain joints."""
        return len(self.joint_names)

    @property
    def ntheta(self) -> int:
        """Parameters of the chain: 108 (6 per placement of the 17 joints, plane, contact), then
        3 per further plane."""
        return len(self.parameter_names)

    def _build(self) -> None:
        ch, m = self.chain, self.model
        for f in (ch.foot_frame, ch.flange_frame, ch.tool_frame):
            if not m.existFrame(f):
                raise PlanecalError(f"the URDF has no frame {f!r} needed by chain {ch.side!r}")
        q = ca.SX.sym("q", self.nq)
        th = ca.SX.sym("theta", self.ntheta)
        k_of = {j: k for k, j in enumerate(ch.placements)}
        qi = {j: i for i, j in enumerate(ch.joints)}

        def placed(urdf_joint):
            M = urdf_origin(m, urdf_joint)
            d = th[6 * k_of[urdf_joint] : 6 * k_of[urdf_joint] + 6]
            R0, p0 = ca.DM(M[:3, :3]), ca.DM(M[:3, 3])
            return R0 @ ca_so3_exp(d[3:6]), p0 + R0 @ d[0:3]

        def along(joints, last_fixed):
            R, p = ca.SX.eye(3), ca.SX.zeros(3)
            for j in joints:
                jid = m.getJointId(j)
                if jid >= m.njoints:
                    raise PlanecalError(f"the URDF has no joint {j!r} needed by chain {ch.side!r}")
                Rj, pj = placed(j)
                R, p = joint_step(R, p, Rj, pj, revolute_axis(m, jid), q[qi[j]])
            Rj, pj = placed(last_fixed)
            return R @ Rj, p + R @ pj

        R_bf, p_bf = along(ch.leg_joints, ch.foot_fixed_joint)  # base -> foot
        R_bw, p_bw = along(ch.upper_joints, ch.flange_fixed_joint)  # base -> flange
        c = th[102:105]
        T_wc = urdf_origin(m, ch.tool_fixed_joint) @ self.contact_in_tool  # flange -> contact
        R_wc = ca.DM(T_wc[:3, :3]) @ ca_rot_axis(0, c[1]) @ ca_rot_axis(1, c[2])
        p_wc = ca.DM(T_wc[:3, 3]) + ca.DM(T_wc[:3, :3]) @ ca.vertcat(0, 0, c[0])
        # foot -> contact
        R_fc = R_bf.T @ R_bw @ R_wc
        p_fc = R_bf.T @ (p_bw + R_bw @ p_wc - p_bf)
        T_fc = ca.vertcat(ca.horzcat(R_fc, p_fc), ca.DM([[0, 0, 0, 1]]))
        self._fk = ca.Function("fk_" + ch.side, [q, th], [T_fc], ["q", "theta"], ["T_foot_contact"])
        for k, (name, P) in enumerate(self.planes_in_foot.items()):
            y = _in_plane(P, th[self.plane_columns(k)], R_fc, p_fc)
            tag = ch.side if k == 0 else f"{ch.side}_{name}"
            fn = ca.Function("f_" + tag, [q, th], [y], ["q", "theta"], ["y"])
            fnj = ca.Function(
                "fj_" + tag,
                [q, th],
                [y, ca.jacobian(y, q), ca.jacobian(y, th)],
                ["q", "theta"],
                ["y", "dy_dq", "dy_dtheta"],
            )
            if k == 0:
                self._f, self._fj = fn, fnj
            else:
                self._more_functions[k] = (fn, fnj)

    # ---- evaluation ----------------------------------------------------------------------

    def foot_to_contact(self, q: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """4x4 pose of the contact frame in the foot frame at one chain posture."""
        q, theta = self._check_q(q)[0], self._check_theta(theta)
        return np.array(self._fk(q, theta))

    def plane_to_contact(
        self, q: np.ndarray, theta: np.ndarray | None = None, plane: int | str = 0
    ) -> np.ndarray:
        """4x4 pose of the contact frame in the (perturbed) frame of ``plane`` at one posture."""
        theta = self._check_theta(theta)
        k = self.plane_index(plane)
        T_fp = self.planes_in_foot[self.plane_names[k]] @ tilt_error(*theta[self.plane_columns(k)])
        return inverse(T_fp) @ self.foot_to_contact(q, theta)

    def evaluate(
        self,
        Q: np.ndarray,
        theta: np.ndarray | None = None,
        jacobians: bool = True,
        plane: int | str | np.ndarray = 0,
    ) -> Evaluation:
        """Measurement (and Jacobians) at N postures Q (N x 15, chain order) and one theta.

        ``plane``: the plane every posture touches (index into `plane_names`, or its name), or
        (N,) indices, one per posture.
        """
        Q = self._check_q(Q)
        theta = self._check_theta(theta)
        if np.ndim(plane) == 0:
            return self._evaluate_on(Q, theta, jacobians, self.plane_index(plane))  # type: ignore[arg-type]
        idx = np.asarray(plane)
        if idx.shape != (Q.shape[0],) or not np.issubdtype(idx.dtype, np.integer):
            raise PlanecalError(
                f"plane indices must be {Q.shape[0]} integers, one per posture; got {idx.shape}"
            )
        y = np.zeros((Q.shape[0], 3))
        jq = np.zeros((Q.shape[0], 3, self.nq)) if jacobians else None
        jt = np.zeros((Q.shape[0], 3, self.ntheta)) if jacobians else None
        for k in np.unique(idx):
            rows = idx == k
            ev = self._evaluate_on(Q[rows], theta, jacobians, self.plane_index(int(k)))
            y[rows] = ev.y
            if jq is not None and jt is not None:
                jq[rows], jt[rows] = ev.jacobians()
        return Evaluation(y, jq, jt)

    def _evaluate_on(
        self, Q: np.ndarray, theta: np.ndarray, jacobians: bool, plane: int
    ) -> Evaluation:
        """`evaluate` of checked postures that all touch plane index ``plane``."""
        ys, jqs, jts = [], [], []
        for s in range(0, Q.shape[0], _MAX_BATCH):
            Qc = Q[s : s + _MAX_BATCH]
            n = Qc.shape[0]
            out = self._mapped(n, jacobians, plane)(Qc.T, theta)
            if jacobians:
                y, jq, jt = (o.full() for o in out)
                jqs.append(jq.reshape(3, n, self.nq).transpose(1, 0, 2))
                jts.append(jt.reshape(3, n, self.ntheta).transpose(1, 0, 2))
            else:
                y = out.full()
            ys.append(y.T)
        if not jacobians:
            return Evaluation(np.vstack(ys), None, None)
        return Evaluation(np.vstack(ys), np.concatenate(jqs), np.concatenate(jts))

    def measure(
        self, Q: np.ndarray, theta: np.ndarray | None = None, plane: int | str | np.ndarray = 0
    ) -> np.ndarray:
        """(N, 3) measurement only."""
        return self.evaluate(Q, theta, jacobians=False, plane=plane).y

    def _mapped(self, n: int, jacobians: bool, plane: int = 0) -> ca.Function:
        """``map`` of the model over n postures on all cores (cached: creating one costs ~10 us
        per posture, evaluating it is what counts)."""
        key = (n, jacobians, plane)
        fn = self._maps.get(key)
        if fn is None:
            if len(self._maps) > 32:
                self._maps.clear()
            f, fj = (self._f, self._fj) if plane == 0 else self._more_functions[plane]
            base = fj if jacobians else f
            fn = base.map(n, "thread", _THREADS) if n >= 8 else base.map(n)
            self._maps[key] = fn
        return fn

    def _check_q(self, Q) -> np.ndarray:
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.ndim != 2 or Q.shape[1] != self.nq or Q.shape[0] == 0:
            raise PlanecalError(
                f"chain {self.chain.side!r} postures must be (N, {self.nq}) "
                f"{self._layout()}; got shape {Q.shape}"
            )
        if not np.all(np.isfinite(Q)):
            bad = np.argwhere(~np.isfinite(Q))[0]
            raise PlanecalError(
                f"chain {self.chain.side!r} posture {bad[0]} has a non-finite "
                f"{self._input_name(bad[1])}"
            )
        return Q

    def _layout(self) -> str:
        """What a posture's columns are, for error messages."""
        return f"joint angles [rad] in chain order {self.joint_names[0]}..{self.joint_names[-1]}"

    def _input_name(self, column: int) -> str:
        return f"angle for {self.joint_names[column]}"

    def _check_theta(self, theta) -> np.ndarray:
        if theta is None:
            return np.zeros(self.ntheta)
        theta = np.asarray(theta, dtype=float).ravel()
        if theta.shape != (self.ntheta,) or not np.all(np.isfinite(theta)):
            raise PlanecalError(
                f"chain {self.chain.side!r} parameters must be {self.ntheta} "
                f"finite values; got shape {theta.shape}"
            )
        return theta


def _in_plane(P: np.ndarray, pl, R_fc, p_fc):
    """(z, roll, pitch) of the contact frame (R_fc, p_fc in the foot frame) in the plane frame
    of nominal pose ``P`` in the foot frame, perturbed by ``pl`` = (z, roll, pitch)."""
    R_fp = ca.DM(P[:3, :3]) @ ca_rot_axis(0, pl[1]) @ ca_rot_axis(1, pl[2])
    p_fp = ca.DM(P[:3, 3]) + ca.DM(P[:3, :3]) @ ca.vertcat(0, 0, pl[0])
    # plane -> contact
    R_pc = R_fp.T @ R_fc
    p_pc = R_fp.T @ (p_fc - p_fp)
    return ca_z_roll_pitch(R_pc, p_pc)


def _checked_transform(T, what: str) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise PlanecalError(f"{what} must be a finite 4x4 transform; got shape {T.shape}")
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
        raise PlanecalError(f"{what} has a rotation block that is not a rotation matrix")
    return T.copy()
