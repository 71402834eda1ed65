"""Which parameters one plane can identify: pivoted QR of the stacked regressor.

Columns with no influence are dropped; the rest are split by a QR decomposition with column
pivoting into independent (base) columns and dependent ones, grouped into the base parameters
``x_b = A x`` (Khalil & Gautier's numerical method, as in the paper).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sl

from planecal.calib.model.plane_contact import (
    PlaneContactModel,
    PlaneLabels,
    Postures,
    build_model,
)
from planecal.calib.model.synthetic import contact_postures
from planecal.core.errors import PlanecalError
from planecal.models import Bench, joint_limits
from planecal.models.parameters import ParameterSpace, is_plane_parameter

Remap = Literal["prior", "paper"]
"""How identified base values become URDF parameters: the paper's (each on its independent
parameter, the dependent ones at 0) or spread by the error model's variances
(`BaseParameters.with_prior_remap`)."""

RANK_TOLERANCE = 1e-8
"""|R_kk| / |R_00| below which a pivoted-QR column counts as dependent. On TALOS the diagonal
falls from ~0.6 to ~1e-14 at the rank, so any value in 1e-12..1e-3 gives the same split."""
GROUPING_ZERO = 1e-9
"""Grouping coefficients below this magnitude are exact zeros with round-off."""
DEFAULT_RANDOM_POSTURES = 100
"""Random contact postures per chain for the identifiability analysis: 300 rows against 108
columns per chain. The rank is generic: it is reached from about 30 postures on and stays the
same for any larger random set (tested), so 100 is a margin, not a tuned number."""


def null_directions(A: np.ndarray, tolerance: float = RANK_TOLERANCE) -> np.ndarray:
    """(d, n) unit vectors of the parameter directions the rows of ``A`` (m, n) leave
    unidentified: right singular vectors whose singular value is at most ``tolerance`` times the
    largest (all of them past the m-th when m < n). The one rank test of the calibration."""
    _, s, Vt = np.linalg.svd(A, full_matrices=A.shape[0] < A.shape[1])  # never U of m x m
    s_all = np.zeros(A.shape[1])
    s_all[: len(s)] = s
    return Vt[s_all <= tolerance * max(s_all[0], 1e-300)]


@dataclass(frozen=True)
class BaseParameters:
    """The base (identifiable) parameters of a regressor and how they group the full ones.

    Attributes:
        space: the full parameter space.
        independent: indices into ``space.names`` kept as base parameters, in pivot order.
        dependent: indices grouped into the base parameters (set to 0 when remapping).
        non_influential: indices whose regressor column is zero (also set to 0).
        A: (N_b, N_p) grouping matrix, ``x_b = A @ x``.
        diag_r: |diagonal| of the pivoted R factor, for the record.
        remap: (N_p, N_b) how base values become URDF parameters, ``x = remap @ x_b`` with
            ``A @ remap = I``; None is the paper's: each base value on its independent
            parameter, the dependent ones at 0 (see `with_prior_remap` for the other).
    """

    space: ParameterSpace
    independent: np.ndarray
    dependent: np.ndarray
    non_influential: np.ndarray
    A: np.ndarray
    diag_r: np.ndarray
    remap: np.ndarray | None = None

    @property
    def n_base(self) -> int:
        """Number N_b of base parameters."""
        return len(self.independent)

    @property
    def names(self) -> tuple[str, ...]:
        """Name of each base parameter: the independent parameter it is anchored on."""
        return tuple(self.space.names[i] for i in self.independent)

    @property
    def not_identifiable(self) -> tuple[str, ...]:
        """Parameters set to zero by the remap (dependent or without influence), sorted."""
        idx = np.concatenate([self.dependent, self.non_influential]).astype(int)
        return tuple(sorted(self.space.names[i] for i in idx))

    def expressions(self) -> list[str]:
        """Human-readable base parameters, e.g. ``a.pz + 0.5*b.pz - c.px``."""
        out = []
        for k, i in enumerate(self.independent):
            text = self.space.names[i]
            for j in np.flatnonzero(self.A[k]):
                if j != i:
                    c = self.A[k, j]
                    text += f" {'+' if c > 0 else '-'} {abs(c):.6g}*{self.space.names[j]}"
            out.append(text)
        return out

    def from_full(self, x: np.ndarray) -> np.ndarray:
        """Base parameters ``A x`` of a full parameter vector (first-order grouping)."""
        return self.A @ np.asarray(x, dtype=float)

    def to_full(self, xb: np.ndarray) -> np.ndarray:
        """URDF-level parameters of base values: ``remap @ xb`` (by default the paper's:
        base values on their independent parameters, the rest 0)."""
        if self.remap is not None:
            return self.remap @ np.asarray(xb, dtype=float)
        x = np.zeros(self.space.size)
        x[self.independent] = xb
        return x

    def regressor(self, J_x: np.ndarray) -> np.ndarray:
        """Base regressor ``J_x @ remap`` (the independent columns for the paper's remap; the
        same matrix for any remap, since ``J_x = J_b A`` and ``A remap = I``)."""
        return J_x[:, self.independent] if self.remap is None else J_x @ self.remap

    def with_prior_remap(self, sigma: np.ndarray) -> BaseParameters:
        """The same base parameters, remapped by prior-weighted minimum norm.

        ``remap = S A^T (A S A^T)^-1`` with ``S = diag(sigma^2)``: of all URDF-level vectors
        with the identified base values, the most probable under independent Gaussian errors of
        standard deviations ``sigma``. The paper's remap puts a whole group (a plane height and
        a chain of link lengths, say) on one parameter; this one spreads it in proportion to the
        variances, so the URDF stays physically plausible for uses beyond the plane (whole-body
        planning).
        """
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape != (self.space.size,) or np.any(sigma < 0):
            raise PlanecalError(f"prior remap needs {self.space.size} standard deviations >= 0")
        S = np.diag(sigma**2)
        R = S @ self.A.T @ np.linalg.inv(self.A @ S @ self.A.T)
        return dataclasses.replace(self, remap=R)


def base_parameters(
    J_x: np.ndarray,
    space: ParameterSpace,
    columns: Sequence[int] | np.ndarray | None = None,
    tolerance: float = RANK_TOLERANCE,
) -> BaseParameters:
    """Base parameters of a stacked regressor ``J_x`` (rows x N_p).

    Args:
        J_x: regressor over many postures, columns in ``space.names`` order.
        space: the parameter space of the columns.
        columns: restrict the analysis to these columns (others become non-influential).
        tolerance: relative rank tolerance on the pivoted R diagonal.
    """
    J_x = np.asarray(J_x, dtype=float)
    if J_x.ndim != 2 or J_x.shape[1] != space.size:
        raise PlanecalError(f"regressor must have {space.size} columns; got {J_x.shape}")
    cand = np.arange(space.size) if columns is None else np.asarray(columns, dtype=int)
    scale = np.abs(J_x[:, cand]).max() if J_x.size else 0.0
    norms = np.linalg.norm(J_x[:, cand], axis=0)
    live = cand[norms > 1e-10 * max(scale, 1e-300) * np.sqrt(J_x.shape[0])]
    dead = np.setdiff1d(np.arange(space.size), live)
    if live.size == 0:
        raise PlanecalError("the regressor has no influential column")
    _, R, piv = sl.qr(J_x[:, live], mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > tolerance * d[0]))
    indep, dep = live[piv[:rank]], live[piv[rank:]]
    beta = (
        sl.solve_triangular(R[:rank, :rank], R[:rank, rank:]) if dep.size else np.zeros((rank, 0))
    )
    beta[np.abs(beta) < GROUPING_ZERO] = 0.0
    A = np.zeros((rank, space.size))
    A[np.arange(rank), indep] = 1.0
    A[:, dep] = beta
    return BaseParameters(space, indep, dep, dead, A, d)


def random_contact_postures(
    model: PlaneContactModel, n_per_chain: int = DEFAULT_RANDOM_POSTURES, seed: int = 0
) -> dict[str, np.ndarray]:
    """Uniform in-limit joint draws projected onto each chain's nominal contact manifold.

    Identifiability must be judged where the measurement lives: at a contact the contact frame
    lies flat on the plane, and there a rotation about the plane normal or a slide along the
    plane changes nothing measured. Unconstrained random postures would count those directions
    as identifiable (63 instead of 58 per chain on TALOS).
    """
    rng = np.random.default_rng(seed)
    return {
        side: contact_postures(cm, np.zeros(cm.ntheta), n_per_chain, rng)
        for side, cm in model.chains.items()
    }


def random_plane_contacts(
    model: PlaneContactModel, n_per_plane: int = DEFAULT_RANDOM_POSTURES, seed: int = 0
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """`random_contact_postures` on every plane of the model: ``n_per_plane`` per chain and
    plane, with the plane each touches.

    The table's are `random_contact_postures`'s (the same draws); plane ``k`` of
    `PlaneContactModel.plane_names` draws from its own stream, ``default_rng([seed, k])``, so a
    model with one more plane has the same postures plus the new plane's.

    Returns:
        (postures, planes): side -> (N, 15) joint angles [rad], side -> (N,) plane indices.
    """
    postures = random_contact_postures(model, n_per_plane, seed)
    planes = {s: np.zeros(len(Q), dtype=int) for s, Q in postures.items()}
    for k in range(1, len(model.plane_names)):
        rng = np.random.default_rng([seed, k])
        for side, cm in model.chains.items():
            Q = contact_postures(cm, np.zeros(cm.ntheta), n_per_plane, rng, plane=k)
            postures[side] = np.vstack([postures[side], Q])
            planes[side] = np.concatenate([planes[side], np.full(len(Q), k)])
    return postures, planes


def random_postures(
    model: PlaneContactModel, n_per_chain: int = DEFAULT_RANDOM_POSTURES, seed: int = 0
) -> dict[str, np.ndarray]:
    """Uniform random in-limit joint draws for each chain (chain joint order), not in contact."""
    rng = np.random.default_rng(seed)
    lim = joint_limits(next(iter(model.chains.values())).model)
    out = {}
    for side, cm in model.chains.items():
        lo = np.array([lim[j][0] for j in cm.joint_names])
        hi = np.array([lim[j][1] for j in cm.joint_names])
        out[side] = rng.uniform(lo, hi, size=(n_per_chain, cm.nq))
    return out


def analyse(
    model: PlaneContactModel,
    postures: Postures | None = None,
    n_per_chain: int = DEFAULT_RANDOM_POSTURES,
    seed: int = 0,
    joints_only: bool = False,
    planes: PlaneLabels | None = None,
) -> BaseParameters:
    """Base parameters of ``model`` over given postures or random in-limit contact postures.

    With ``joints_only`` only the 15 revolute-joint placements of each chain are analysed (no
    foot frame, flange or plane parameters): the set the paper's counts (57 / 110) refer to.
    ``planes``: the plane of each given posture (default: the table); without postures, a model
    of several planes draws ``n_per_chain`` on each (`random_plane_contacts`).
    """
    if postures is None:
        postures, planes = random_plane_contacts(model, n_per_chain, seed)
    J_x, _ = model.evaluate(postures, planes=planes).jacobians()
    cols = None
    if joints_only:
        placements = {j for cm in model.chains.values() for j in cm.chain.joints}
        cols = [
            i
            for i, n in enumerate(model.space.names)
            if not is_plane_parameter(n) and n.rsplit(".", 1)[0] in placements
        ]
    return base_parameters(J_x, model.space, cols)


def report(
    bench: Bench | None = None,
    n_per_chain: int = DEFAULT_RANDOM_POSTURES,
    seed: int = 0,
    elastic: bool = False,
) -> dict:
    """Identifiability of each chain and of both chains together (torso shared).

    With ``elastic`` the chains are `planecal.calib.model.elastic`'s (two hip-flex compliances
    per leg) under random ankle loads (`planecal.calib.model.synthetic.synthetic_wrenches`):
    each compliance is a base parameter of its own as long as the load varies between postures
    (under one constant load it would act as one more constant hip rotation).

    Returns:
        {"left" | "right" | "combined": {"n_params", "n_base", "n_base_joints_only",
        "base_parameters", "base_expressions", "not_identifiable"}, "postures_per_chain", "seed"}
    """
    if elastic:
        from planecal.calib.model.elastic import build_elastic_model

        full = build_elastic_model(bench)
    else:
        full = build_model(bench)
    postures = random_contact_postures(full, n_per_chain, seed)
    out: dict = {
        "postures_per_chain": n_per_chain,
        "seed": seed,
        "posture_kind": "random in-limit joint draws projected onto the nominal contact",
    }
    groups = [(s, (s,)) for s in full.chains] + [("combined", tuple(full.chains))]
    for label, sides in groups:
        m = PlaneContactModel({s: full.chains[s] for s in sides})
        sub = {s: postures[s] for s in sides}
        b = analyse(m, sub)
        bj = analyse(m, sub, joints_only=True)
        out[label] = {
            "n_params": m.space.size,
            "n_base": b.n_base,
            "n_base_joints_only": bj.n_base,
            "base_parameters": list(b.names),
            "base_expressions": b.expressions(),
            "not_identifiable": list(b.not_identifiable),
        }
    return out
