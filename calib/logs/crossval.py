"""K-fold cross-validation on the training postures, and the noise level it selects.

How strongly the prior should hold (the noise level of
`planecal.calib.estimation.estimators.Method`) is a choice
that the held-out files must not make. Cross-validation makes it from the training postures
alone: each fold is calibrated without its postures (plane fit included) and predicts them.
A method's score is its cross-validated RMS relative to that of the nominal robot (method
"plane"), averaged over z, roll, pitch and the chains: unitless, so millimetres and degrees
count alike, and < 1 where calibrating helps.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planecal.calib.estimation.estimators import Method, NoiseKind, manifold_regressor
from planecal.calib.estimation.residuals import COMPONENTS, residual_stats
from planecal.calib.logs.log_calibration import calibrate, folds, nominal_model
from planecal.models import Bench

NOISE_GRID: tuple[tuple[NoiseKind, float], ...] = (
    ("contact", 0.001),
    ("contact", 0.002),
    ("contact", 0.004),
    ("contact", 0.008),
    *(("encoder", float(np.deg2rad(d))) for d in (0.05, 0.1, 0.2, 0.4, 0.8)),
)
"""Candidate noise models of the MAP estimator: contact noise [m and rad], encoder [rad]; a
factor 2 apart, wide enough that the selected one lies inside (on the real TALOS logs: encoder
0.2 deg for the left chain and both chains, 0.4 deg for the right)."""
DEFAULT_FOLDS = 5


@dataclass(frozen=True)
class CrossValidation:
    """Held-out predictions of one method over all folds.

    Attributes:
        method: the method cross-validated.
        k: number of folds.
        stats: per chain, `residual_stats` of the predictions of its held-out postures.
    """

    method: Method
    k: int
    stats: dict[str, dict]

    def score(self, baseline: CrossValidation) -> float:
        """Mean ratio of this RMS to the baseline's over chains and z, roll, pitch."""
        return float(
            np.mean(
                [
                    self.stats[s]["rms"][c] / baseline.stats[s]["rms"][c]
                    for s in self.stats
                    for c in COMPONENTS
                ]
            )
        )

    def to_json_dict(self, baseline: CrossValidation | None = None) -> dict:
        """Report entry (with ``baseline``: the `score` against it as well)."""
        d = {"method": self.method.to_json_dict(), "folds": self.k, "held_out": self.stats}
        if baseline is not None:
            d["score"] = self.score(baseline)
        return d


def cross_validate(
    train: Mapping[str, np.ndarray],
    method: Method,
    k: int = DEFAULT_FOLDS,
    seed: int = 0,
    bench: Bench | None = None,
    robot: pin.Model | None = None,
    J_manifold: np.ndarray | None = None,
    progress: Callable[[], None] | None = None,
    groups: Sequence[str] = (),
) -> CrossValidation:
    """K-fold cross-validation of ``method`` on ``train`` (side -> (N, 15) postures [rad]).

    Args:
        train: side -> (N, 15) recorded postures [rad].
        method: the estimator cross-validated.
        k: number of folds.
        seed: seeds the split into folds (and the manifold's postures).
        bench: the nominal bench of the plane fits (default: the default bench).
        robot: the nominal robot (default: nominal TALOS).
        J_manifold: `planecal.calib.estimation.estimators.manifold_regressor` shared by the
            folds (computed once from the model fitted to all of ``train`` if None).
        progress: called after each fold's calibration.
        groups: the compliant joint groups of postures with joint torques
            (`planecal.calib.logs.log_calibration.nominal_model`).
    """
    if J_manifold is None:
        J_manifold = manifold_regressor(nominal_model(train, bench, robot, groups)[0], seed=seed)
    pred: dict[str, list[np.ndarray]] = {s: [] for s in train}
    for fold_train, fold_test in folds(train, k, seed):
        cal = calibrate(fold_train, method, bench, robot, J_manifold, groups)
        for s, y in cal.measure(fold_test).items():
            pred[s].append(y)
        if progress:
            progress()
    return CrossValidation(method, k, {s: residual_stats(np.vstack(p)) for s, p in pred.items()})


def noise_candidates(
    grid: Sequence[tuple[NoiseKind, float]] = NOISE_GRID, template: Method | None = None
) -> list[Method]:
    """MAP methods, one per (noise kind, sigma) of ``grid`` (prior sigmas from ``template``)."""
    t = template or Method()
    return [Method("map", "gls", kind, sigma, t.sigmas, t.compliance_sigma) for kind, sigma in grid]


def select_by_cv(
    train: Mapping[str, np.ndarray],
    candidates: Sequence[Method],
    k: int = DEFAULT_FOLDS,
    seed: int = 0,
    **kwargs,
) -> tuple[Method, CrossValidation, list[CrossValidation]]:
    """The candidate with the best cross-validated score.

    Args:
        train: side -> (N, 15) recorded postures [rad].
        candidates: the methods compared (each scored against the "plane" baseline).
        k: number of folds.
        seed: seeds the folds (the same split for every candidate).
        **kwargs: passed to `cross_validate` (bench, robot, J_manifold, progress, groups).

    Returns:
        (best method, the baseline's cross-validation, each candidate's), in candidate order.
    """
    if kwargs.get("J_manifold") is None:
        model = nominal_model(
            train, kwargs.get("bench"), kwargs.get("robot"), kwargs.get("groups", ())
        )[0]
        kwargs["J_manifold"] = manifold_regressor(model, seed=seed)
    baseline = cross_validate(train, Method("plane"), k, seed, **kwargs)
    cvs = [cross_validate(train, m, k, seed, **kwargs) for m in candidates]
    best = min(range(len(cvs)), key=lambda i: cvs[i].score(baseline))
    return candidates[best], baseline, cvs
