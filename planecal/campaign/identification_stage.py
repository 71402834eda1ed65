"""Identify both chains jointly (torso shared) from the contacts the controller declared good.

The controller can declare a 2-point contact aligned (its F/T estimate is biased by the nominal
model), or a contact whose third fingertip rests on the table's edge, and such a posture misleads
the calibration. Without peeking at the truth, the identification rejects contacts whose
studentized residual (`planecal.calib.studentized_d2`: the Mahalanobis norm under the residual's
own covariance, leverage removed) is implausible (chi2 with 3 degrees of freedom, 0.1 % tail,
scaled by the median when the noise model is too optimistic), one at a time, refitting after
each, at most ``max_rejected_fraction`` of them, and never one whose removal would leave a base
parameter unidentified.

The estimator is the paper's: Levenberg-Marquardt on the base parameters. When it does not
converge, the data leave a direction nearly flat and LM crawls along it (measured on the paper
campaign, 27 contacts per chain: the cost fell by 0.02 in 100 iterations while a base parameter
moved 0.1 m and the unseen-posture error of the left chain grew from 0.3 to 19 mm). The
estimate is then the MAP one, with the error model's prior on the base parameters
(`planecal.calib.GaussianPrior.from_error_sigmas`), and the report says so.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from planecal.calib import (
    BaseParameters,
    CalibrationResult,
    ErrorSigmas,
    GaussianPrior,
    IdentificationProblem,
    NoiseModel,
    PlaneContactModel,
    build_identification_problem,
    solve,
    studentized_d2,
)
from planecal.calib.estimation.identify import rank_deficiency
from planecal.errors import PlanecalError

_CHI2_MEDIAN_3 = float(stats.chi2.median(3))
_CHI2_TAIL_3 = float(stats.chi2.ppf(0.999, 3))
LM = "levenberg_marquardt"
MAP_FALLBACK = "map_after_lm_failed"
"""The estimators of `identify_contacts`: LM, or MAP with the error model's prior when LM did
not converge."""


def fallback_prior(base: BaseParameters) -> GaussianPrior:
    """The MAP fallback's prior: the error model's, flat on compliances."""
    return GaussianPrior.from_error_sigmas(base, ErrorSigmas(), flat=("*.compliance",))


def estimate(model: PlaneContactModel, base: BaseParameters, postures: dict,
             noise: NoiseModel, weighting: str, max_iterations: int = 100
             ) -> tuple[CalibrationResult, str]:
    """LM; MAP with the error model's prior when LM does not converge within
    ``max_iterations`` (and the noise model is known, which MAP needs to weigh data against
    prior)."""
    res = solve(build_identification_problem(model, postures, noise, weighting, base),
                max_iterations)
    if res.converged or weighting != "gls" or not noise.is_known:
        return res, LM
    return solve(build_identification_problem(model, postures, noise, weighting, base,
                                              prior=fallback_prior(base)), max_iterations), \
        MAP_FALLBACK


def residual_d2(model: PlaneContactModel, result: CalibrationResult, postures: dict,
                noise: NoiseModel, weighting: str, estimator: str = LM) -> np.ndarray:
    """Each posture's studentized squared Mahalanobis residual at the estimate (chain order);
    relative to the median (chi2 3-dof units) when the noise is unknown and unweighted."""
    prior = fallback_prior(result.base) if estimator == MAP_FALLBACK else None
    problem = IdentificationProblem(model, result.base, model.check_postures(postures), noise,
                                    weighting, prior)
    d2 = studentized_d2(problem, result.xb)
    return d2 if weighting == "gls" or noise.is_known else d2 / np.median(d2) * _CHI2_MEDIAN_3


def identify_contacts(model: PlaneContactModel, base: BaseParameters,
                      contacts: list[dict], noise: NoiseModel, weighting: str = "gls",
                      max_rejected_fraction: float = 0.1) -> tuple[CalibrationResult, list[dict],
                                                                   list[dict], str]:
    """Calibrate from the successful contacts, rejecting implausible ones.

    Returns:
        The result, the contacts used, the contacts rejected (each with its ``d2``), the
        estimator (`LM` or `MAP_FALLBACK`).
    """
    used = [c for c in contacts if c["success"] and c["q_encoders"] is not None]
    rejected: list[dict] = []
    max_rej = int(max_rejected_fraction * len(used))
    while True:
        postures = postures_of(model, used)
        res, estimator = estimate(model, base, postures, noise, weighting)
        d2 = residual_d2(model, res, postures, noise, weighting, estimator)
        threshold = _CHI2_TAIL_3 * max(1.0, float(np.median(d2)) / _CHI2_MEDIAN_3)
        order = [c for s in model.space.chains for c in used if c["side"] == s]
        bad = None
        if len(rejected) < max_rej:
            for i in np.argsort(-d2):
                if d2[i] <= threshold:
                    break
                if _identifiable(model, res, [c for c in order if c is not order[i]]):
                    bad = int(i)
                    break
        if bad is None:
            return res, order, rejected, estimator
        rejected.append({**order[bad], "d2": float(d2[bad]), "d2_threshold": threshold})
        used = [c for c in used if c is not order[bad]]


def _identifiable(model: PlaneContactModel, res: CalibrationResult, contacts: list[dict]) -> bool:
    """Whether ``contacts`` still identify every base parameter (at the current estimate)."""
    st = model.evaluate(postures_of(model, contacts), res.base.to_full(res.xb))
    return not rank_deficiency(res.base.regressor(st.J_x))


def compliance_test(result: CalibrationResult, alpha: float) -> dict:
    """Whether an elastic fit's compliances differ from zero at level ``alpha``: the Wald
    statistic (`CalibrationResult.compliance_wald`) against its chi2 quantile. ``kept``: the
    elastic model stays (always with ``alpha`` 0); otherwise the geometric model is fitted."""
    w, dof = result.compliance_wald()
    threshold = float(stats.chi2.isf(alpha, dof)) if alpha > 0 else 0.0
    return {"statistic": w, "dof": dof, "alpha": alpha, "threshold": threshold,
            "p_value": float(stats.chi2.sf(w, dof)), "kept": bool(alpha == 0 or w > threshold)}


def with_ankle_wrench(contact: dict) -> dict:
    """A contact record whose posture is the elastic model's: its 15 chain joints then its own
    ankle's recorded wrench (`planecal.calib.model.elastic`)."""
    if not contact["success"] or contact["q_encoders"] is None:
        return contact
    w = (contact.get("ankle_wrenches") or {}).get(contact["side"])
    if w is None:
        raise PlanecalError(f"contact {contact['side']} row {contact.get('row')} was recorded "
                            "without ankle wrenches, which the elastic model needs; play the "
                            "experiment again (a new output folder)")
    return {**contact, "q_encoders": [*contact["q_encoders"], *w]}


def postures_of(model: PlaneContactModel, contacts: list[dict]) -> dict[str, np.ndarray]:
    """The recorded chain postures of ``contacts``, per chain of ``model`` that has any."""
    return {s: np.array([c["q_encoders"] for c in contacts if c["side"] == s])
            for s in model.space.chains if any(c["side"] == s for c in contacts)}
