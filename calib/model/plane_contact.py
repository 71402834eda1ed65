"""Several chains evaluated together over one parameter vector (shared torso parameters)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from planecal.calib.model.kinematics import ChainModel
from planecal.core.errors import InvalidName, PlanecalError
from planecal.models import CHAIN_NAMES, Bench, BenchPlane, load_pinocchio_model
from planecal.models.parameters import ParameterSpace

Postures = Mapping[str, np.ndarray]
"""Chain side -> (N, 15) joint angles [rad] in chain order."""
PlaneLabels = Mapping[str, np.ndarray]
"""Chain side -> (N,) index of the plane each of its postures touches (`ChainModel.plane_names`);
a side not given touches the table (index 0) only."""


class Stacked(NamedTuple):
    """Measurements of all chains' postures, chain after chain (`ParameterSpace.chains` order)."""

    y: np.ndarray
    """(M, 3) height [m], roll, pitch [rad] of each contact frame in its plane frame."""
    side: np.ndarray
    """(M,) chain side of each row of ``y``."""
    J_x: np.ndarray | None
    """(3M, Np) Jacobian in the full parameter vector; rows follow ``y.ravel()``."""
    J_q: np.ndarray | None
    """(M, 3, nq) Jacobian in each posture's inputs: the 15 chain joints (then, for elastic
    chains, the 6 ankle-wrench components)."""
    plane: np.ndarray | None = None
    """(M,) index of the plane each row of ``y`` is measured in (0: the table)."""

    def jacobians(self) -> tuple[np.ndarray, np.ndarray]:
        """``(J_x, J_q)`` of a stack evaluated with ``jacobians=True``.

        Raises:
            PlanecalError: the stack was evaluated without them.
        """
        if self.J_x is None or self.J_q is None:
            raise PlanecalError("these measurements were evaluated without jacobians")
        return self.J_x, self.J_q


class PlaneContactModel:
    """The chains of one calibration, sharing the parameters they have in common.

    Args:
        chains: chain side -> `ChainModel` (its nominal planes and contact frame included);
            every chain knows the same planes in the same order.
    """

    def __init__(self, chains: Mapping[str, ChainModel]):
        if not chains:
            raise PlanecalError("a plane-contact model needs at least one chain")
        self.chains = dict(chains)
        planes = {cm.plane_names for cm in self.chains.values()}
        if len(planes) != 1:
            raise PlanecalError(f"the chains of one model must know the same planes; got {planes}")
        self.plane_names: tuple[str, ...] = planes.pop()
        """The bench's planes, by index: the table first."""
        self.space = ParameterSpace.for_chains(
            list(self.chains),
            {s: getattr(cm, "extra_parameter_names", ()) for s, cm in self.chains.items()},
        )
        self._cols = {s: self.space.chain_columns(s) for s in self.chains}

    def chain(self, side: str) -> ChainModel:
        """The model of chain ``side`` (InvalidName if it is not one of them)."""
        if side not in self.chains:
            raise InvalidName("chain", side, self.chains)
        return self.chains[side]

    def check_postures(self, postures: Postures) -> dict[str, np.ndarray]:
        """Validated copy: known sides only, (N, 15) finite arrays, at least one posture."""
        out = {}
        for side, Q in postures.items():
            cm = self.chain(side)
            if np.size(Q) == 0:
                continue
            out[side] = cm._check_q(Q)
        if not out:
            raise PlanecalError("no postures given")
        return out

    def evaluate(
        self,
        postures: Postures,
        x: np.ndarray | None = None,
        jacobians: bool = True,
        planes: PlaneLabels | None = None,
    ) -> Stacked:
        """Measurements (and Jacobians) of every posture at full parameters ``x`` (Np,).

        ``planes``: the plane each posture touches, per chain (default: all on the table).
        """
        postures = self.check_postures(postures)
        planes = planes or {}
        x = np.zeros(self.space.size) if x is None else np.asarray(x, dtype=float)
        if x.shape != (self.space.size,):
            raise PlanecalError(
                f"parameter vector must have {self.space.size} values; got {x.shape}"
            )
        ys, sides, labels, jxs, jqs = [], [], [], [], []
        for side in self.space.chains:
            if side not in postures:
                continue
            n = postures[side].shape[0]
            plane = np.asarray(planes[side]) if side in planes else np.zeros(n, dtype=int)
            ev = self.chains[side].evaluate(
                postures[side], x[self._cols[side]], jacobians, plane if side in planes else 0
            )
            ys.append(ev.y)
            sides.append(np.full(n, side))
            labels.append(plane)
            if jacobians:
                J = np.zeros((3 * n, self.space.size))
                dy_dq, dy_dtheta = ev.jacobians()
                J[:, self._cols[side]] = dy_dtheta.reshape(3 * n, -1)
                jxs.append(J)
                jqs.append(dy_dq)
        return Stacked(
            np.vstack(ys),
            np.concatenate(sides),
            np.vstack(jxs) if jacobians else None,
            np.concatenate(jqs) if jacobians else None,
            np.concatenate(labels),
        )


def build_model(
    bench: Bench | None = None,
    chains: Sequence[str] = CHAIN_NAMES,
    robot: pin.Model | None = None,
    planes: Sequence[BenchPlane] = (),
) -> PlaneContactModel:
    """Nominal plane-contact model of ``chains`` on a bench (default: the default bench).

    Args:
        bench: table, gripper and standing feet giving each chain's nominal plane and contact.
        chains: chain sides to include.
        robot: Pinocchio model holding the nominal placements (default: nominal TALOS URDF).
        planes: further planes of the bench beside the table, in order (default: the table only).
    """
    bench = bench or Bench()
    robot = robot if robot is not None else load_pinocchio_model()
    names = [p.name for p in planes]
    if len(set(names)) != len(names):
        raise PlanecalError(f"plane names must be distinct; got {', '.join(names)}")
    return PlaneContactModel(
        {
            s: ChainModel(
                s,
                bench.plane_in_foot(s),
                bench.contact_in_tool(s),
                robot,
                {p.name: bench.in_foot(s, p.plane_in_world()) for p in planes},
            )
            for s in chains
        }
    )
