"""Measurement noise of a plane contact, propagated from the joint encoders.

The three measured numbers (z [m], roll, pitch [rad]) come from the encoders through df/dq, so
their noise is correlated and of mixed units: ``Sigma_i = J_q,i Sigma_q J_q,i^T + Sigma_extra``.
Weighting each posture by ``Sigma_i^-1`` (generalised least squares) is what makes the estimator
efficient and its covariance honest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from planecal.core.errors import PlanecalError

Weighting = Literal["gls", "unweighted"]
"""How contact rows are weighted: "gls" whitens them by the covariance propagated from the
encoders (this module's `NoiseModel`), "unweighted" takes them as they are."""
WEIGHTINGS: tuple[str, ...] = get_args(Weighting)


@dataclass(frozen=True)
class NoiseModel:
    """Encoder and contact noise.

    Attributes:
        encoder_sigma_rad: standard deviation of each encoder reading [rad].
        encoder_resolution_rad: encoder quantisation step [rad] (adds step^2 / 12 variance).
        contact_sigma: extra noise of the contact itself (z [m], roll [rad], pitch [rad]), e.g.
            contact compliance; independent of the encoders.
        wrench_sigma_n: ankle F/T force noise per component [N] (elastic models only: their
            postures carry the ankle wrench after the 15 joints).
        wrench_sigma_nm: ankle F/T moment noise per component [N m].
    """

    encoder_sigma_rad: float = 0.0
    encoder_resolution_rad: float = 0.0
    contact_sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wrench_sigma_n: float = 0.0
    wrench_sigma_nm: float = 0.0

    def __post_init__(self):
        vals = (
            self.encoder_sigma_rad,
            self.encoder_resolution_rad,
            *self.contact_sigma,
            self.wrench_sigma_n,
            self.wrench_sigma_nm,
        )
        if len(self.contact_sigma) != 3 or any((not np.isfinite(v)) or v < 0 for v in vals):
            raise PlanecalError(
                "noise standard deviations must be finite and >= 0, and "
                f"contact_sigma has 3 values (z, roll, pitch); got {vals}"
            )

    @property
    def joint_variance(self) -> float:
        """Variance [rad^2] of one encoder reading."""
        return self.encoder_sigma_rad**2 + self.encoder_resolution_rad**2 / 12.0

    @property
    def is_known(self) -> bool:
        """True when the model gives an absolute noise level (covariances need no rescaling)."""
        return self.joint_variance > 0 or any(s > 0 for s in self.contact_sigma)

    def input_variances(self, n_inputs: int) -> np.ndarray:
        """Variance of each posture input: 15 joints [rad^2], then (elastic) 3 forces [N^2]
        and 3 moments [N^2 m^2], then (loaded, `planecal.calib.model.loaded`) 15 joint torques,
        computed from the posture and given no noise of their own."""
        if n_inputs not in (15, 21, 36):
            raise PlanecalError(
                f"postures have 15 joints (21 with the ankle wrench, 36 with the joint torques "
                f"too); got {n_inputs} inputs"
            )
        v = [self.joint_variance] * 15
        if n_inputs >= 21:
            v += [self.wrench_sigma_n**2] * 3 + [self.wrench_sigma_nm**2] * 3
        v += [0.0] * (n_inputs - 21 if n_inputs > 21 else 0)
        return np.array(v)

    def covariances(self, J_q: np.ndarray) -> np.ndarray:
        """(M, 3, 3) covariance of each posture's measurement from its (M, 3, nq) J_q: the
        encoders' (and with an ankle wrench, the F/T sensor's) noise propagated."""
        v = self.input_variances(J_q.shape[-1])
        S = np.einsum("mij,j,mkj->mik", J_q, v, J_q)
        S += np.diag(np.square(self.contact_sigma))[None]
        return S

    def whitening(self, J_q: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """(M, 3, 3) matrices ``L_i^-1`` with ``L_i L_i^T = Sigma_i``: rows multiplied by them
        have unit covariance (GLS). ``rows`` names the postures in the error message."""
        S = self.covariances(J_q)
        try:
            return np.linalg.inv(np.linalg.cholesky(S))
        except np.linalg.LinAlgError:
            idx = np.arange(len(S)) if rows is None else np.asarray(rows)
            bad = [int(idx[i]) for i in range(len(S)) if np.linalg.eigvalsh(S[i])[0] <= 0]
            raise PlanecalError(
                f"postures {bad[:8]} have a singular measurement covariance (the contact does "
                "not depend on the joints there); drop them or use weighting 'unweighted'"
            ) from None
