"""Calibration from recorded contacts whose table pose is unknown: fit the plane, then identify.

Each chain's nominal plane is fitted to its own nominal contact frames
(`planecal.calib.logs.plane_fit`):
the chains of a real robot may be recorded on different days with the table moved in between,
so each keeps its own plane (and contact) parameters in its own foot frame; the torso is shared.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planecal.calib.estimation.estimators import Method, estimate, manifold_regressor
from planecal.calib.estimation.identify import CalibrationResult
from planecal.calib.estimation.residuals import residual_stats
from planecal.calib.logs.plane_fit import PlaneFit, fit_plane
from planecal.calib.model.elastic import WRENCH_SIZE, ElasticChainModel
from planecal.calib.model.kinematics import ChainModel
from planecal.calib.model.loaded import TORQUE_SIZE, LoadedChainModel, joint_groups
from planecal.calib.model.plane_contact import PlaneContactModel, Postures
from planecal.models import Bench, load_pinocchio_model


@dataclass(frozen=True)
class LogCalibration:
    """A calibration of one or two chains from recorded postures.

    Attributes:
        model: the nominal model, each chain with its fitted plane.
        planes: the plane fit of each chain.
        method: how the parameters were estimated.
        result: the identification result.
        contact_in_tool: nominal contact frame of each chain in its tool frame (4x4).
    """

    model: PlaneContactModel
    planes: dict[str, PlaneFit]
    method: Method
    result: CalibrationResult
    contact_in_tool: dict[str, np.ndarray]

    @property
    def x(self) -> np.ndarray:
        """Identified full parameter vector [m or rad] (in ``model.space`` order)."""
        return self.result.base.to_full(self.result.xb)

    def measure(self, postures: Postures, calibrated: bool = True) -> dict[str, np.ndarray]:
        """(N, 3) z [m], roll, pitch [rad] of each chain's postures, calibrated or nominal."""
        x = self.x if calibrated else None
        st = self.model.evaluate(postures, x, jacobians=False)
        return {s: st.y[st.side == s] for s in dict.fromkeys(st.side)}

    def residuals(self, postures: Postures) -> dict[str, dict]:
        """Per chain {"before": stats, "after": stats} (`planecal.calib.residual_stats`)."""
        before, after = self.measure(postures, False), self.measure(postures, True)
        return {
            s: {"before": residual_stats(before[s]), "after": residual_stats(after[s])}
            for s in before
        }

    def residuals_table_refitted(self, postures: Postures) -> dict[str, dict]:
        """Like `residuals`, with each chain's table plane fitted anew to ``postures``.

        Held-out contacts recorded on another day may see the table elsewhere; refitting only
        the plane (3 numbers per chain, robot parameters kept) tells how much of the held-out
        error is the table's and how much the robot's.
        """
        out = {}
        for s, Q in postures.items():
            cm = self.model.chain(s)
            theta = self.x[self.model.space.chain_columns(s)]
            out[s] = {
                "before": fit_plane(cm, Q).residuals_fit,
                "after": fit_plane(cm, Q, theta).residuals_fit,
            }
        return out


def nominal_model(
    train: Postures,
    bench: Bench | None = None,
    robot: pin.Model | None = None,
    groups: Sequence[str] = (),
) -> tuple[PlaneContactModel, dict[str, PlaneFit]]:
    """Model whose chains have their planes fitted to ``train``, starting from ``bench``'s.

    Postures of 21 columns (joints then ankle wrench) make it elastic
    (`planecal.calib.model.elastic`, both hip-flex axes per leg); of 36 (the joint torques
    too), loaded (`planecal.calib.model.loaded`, the joint ``groups`` compliant as well). The
    plane is fitted with the rigid chain (zero compliance) either way."""
    bench = bench or Bench()
    robot = robot if robot is not None else load_pinocchio_model()
    planes: dict[str, PlaneFit] = {}
    chains: dict[str, ChainModel] = {}
    for side, Q in train.items():
        contact = bench.contact_in_tool(side)
        guess = ChainModel(side, bench.plane_in_foot(side), contact, robot)
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        planes[side] = fit_plane(guess, Q[:, :15])
        if Q.shape[1] == 15 + WRENCH_SIZE + TORQUE_SIZE:
            chains[side] = LoadedChainModel(
                side,
                planes[side].plane_in_foot,
                contact,
                robot,
                groups=joint_groups(side, groups),
            )
        elif Q.shape[1] == 15 + WRENCH_SIZE:
            chains[side] = ElasticChainModel(side, planes[side].plane_in_foot, contact, robot)
        else:
            chains[side] = ChainModel(side, planes[side].plane_in_foot, contact, robot)
    return PlaneContactModel(chains), planes


def calibrate(
    train: Postures,
    method: Method | None = None,
    bench: Bench | None = None,
    robot: pin.Model | None = None,
    J_manifold: np.ndarray | None = None,
    groups: Sequence[str] = (),
) -> LogCalibration:
    """Fit each chain's plane to ``train``, then identify with ``method``.

    Args:
        train: recorded postures [rad], side -> (N, 15) in chain order.
        method: estimator (default: `Method()`).
        bench: guesses of the table and the gripper (default bench).
        robot: nominal Pinocchio model (default: nominal TALOS).
        J_manifold: `planecal.calib.estimation.estimators.manifold_regressor` to reuse (computed if
        None).
        groups: the compliant joint groups of postures with joint torques (`nominal_model`).
    """
    bench = bench or Bench()
    method = method or Method()
    train = {s: np.asarray(Q, dtype=float) for s, Q in train.items()}
    model, planes = nominal_model(train, bench, robot, groups)
    if J_manifold is None:
        J_manifold = manifold_regressor(model)
    result = estimate(method, model, train, J_manifold)
    return LogCalibration(
        model, planes, method, result, {s: bench.contact_in_tool(s) for s in train}
    )


def folds(
    postures: Mapping[str, np.ndarray], k: int, seed: int = 0
) -> list[tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]:
    """``k`` (train, test) splits; each posture of each chain is tested exactly once."""
    rng = np.random.default_rng(seed)
    assign = {s: rng.permutation(len(Q)) % k for s, Q in postures.items()}
    out = []
    for f in range(k):
        train = {s: Q[assign[s] != f] for s, Q in postures.items()}
        test = {s: Q[assign[s] == f] for s, Q in postures.items() if np.any(assign[s] == f)}
        if test:
            out.append((train, test))
    return out
