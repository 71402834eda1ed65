"""Orchestration of ``planecal identify``: logs in, report and calibrated URDF out.

Everything is computed before anything is written: the URDF (and, for the elastic model,
compliance.json) are written together once the identification has succeeded, so a failure leaves
no half-written file behind. The logs' chain angles must lie within the joints' limits
(`LIMIT_TOLERANCE_RAD` beyond them); a calibrated model worse than the nominal one on the
held-out logs is reported with a warning.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from tqdm import tqdm

from planecal.calib.estimation.estimators import Method, MethodName, NoiseKind, manifold_regressor
from planecal.calib.logs.crossval import NOISE_GRID, noise_candidates, select_by_cv
from planecal.calib.logs.joint_log import (
    LIMIT_TOLERANCE_RAD,
    read_chain_configurations,
    read_chain_postures,
)
from planecal.calib.logs.loaded_logs import (
    CONTACT_FORCE_N,
    family_fits,
    select_loaded,
    table_normals,
    with_static_loads,
)
from planecal.calib.logs.log_calibration import LogCalibration, calibrate, nominal_model
from planecal.calib.model.compliance_io import compliance_document, write_compliance
from planecal.calib.model.elastic import with_wrenches
from planecal.calib.model.loads import gravity_ankle_wrenches
from planecal.calib.model.noise import Weighting
from planecal.core.atomic import staged_folder
from planecal.core.errors import PlanecalError, check_choice
from planecal.models import Bench, Gripper, Table, load_pinocchio_model
from planecal.models.lie import tilt_error
from planecal.models.urdf import write_urdf


def identify_from_logs(
    chains: Sequence[str],
    train: Sequence[Path],
    validate: Sequence[Path],
    method: MethodName = "map",
    weighting: Weighting = "gls",
    noise: tuple[Literal["cv"] | NoiseKind, float | None] = ("cv", None),
    folds: int = 5,
    table_height_m: float = 0.70,
    contact_depth_m: float = 0.16,
    out: Path = Path("calibrated.urdf"),
    seed: int = 0,
    model: str = "geometric",
    quiet: bool = False,
    contact_force_n: float = CONTACT_FORCE_N,
) -> dict:
    """Calibrate ``chains`` from the ``train`` logs, validate on ``validate``, write the URDF.

    Args:
        chains: chain sides; two chains are identified together (torso shared).
        train: joint logs (`planecal.calib.logs.joint_log`) of the calibration.
        validate: joint logs of the validation (none: no validation).
        method: the estimator's name (`planecal.calib.estimation.estimators.Method`).
        weighting: the estimator's weighting ("gls" for "map").
        noise: for "map": ("cv", None) to choose it by cross-validation on ``train``, or
            (kind, sigma) with kind "contact" [m and rad] or "encoder" [rad].
        folds: folds of the cross-validation.
        table_height_m: initial guess of the table's height [m].
        contact_depth_m: initial guess of the gripper's contact depth [m].
        out: path of the calibrated URDF.
        seed: seeds the identifiability postures and the folds.
        model: "geometric", or "elastic": both hip-flex compliances of each leg as well
            (`planecal.calib.model.elastic`), the ankle loads from gravity alone (the logs hold
            no force data; rule in `planecal.calib.model.loads`); writes ``compliance.json``
            beside the URDF; or "loaded": the elastic model plus the compliance of joint groups
            under their static torques, groups, prior and noise chosen by cross-validation on
            ``train`` (`planecal.calib.logs.loaded_logs`; method "map" with noise "cv" only).
        quiet: no progress bar (there is none either when stderr is not a terminal).
        contact_force_n: "loaded": the hand's normal force on the table [N].

    Returns:
        The report: per chain "train" / "validation" / "validation_table_refitted" (each
        "before" / "after" `planecal.calib.residual_stats`), "plane_initialisation", ...
    """
    bench = Bench(
        table=Table(height_m=table_height_m), gripper=Gripper(contact_depth_m=contact_depth_m)
    )
    check_choice("model", model, ("geometric", "elastic", "loaded"))
    kind, sigma = noise
    if model == "loaded" and (method != "map" or kind != "cv"):
        raise PlanecalError(
            "--model loaded chooses its joint groups and noise by cross-validation: use "
            "--method map (the default) without --noise"
        )
    Q_train = read_chain_postures(train, chains, LIMIT_TOLERANCE_RAD)
    Q_val = read_chain_postures(validate, chains, LIMIT_TOLERANCE_RAD) if validate else None
    if model == "elastic":
        Q_train = _with_gravity_loads(Q_train, train, chains)
        Q_val = _with_gravity_loads(Q_val, validate, chains) if Q_val is not None else None
    groups: tuple[str, ...] = ()
    selection = None
    if model == "loaded":
        normals = table_normals(Q_train, bench)  # the training logs' table
        Q_train = with_static_loads(Q_train, train, normals, contact_force_n, bench)
        if Q_val is not None:
            Q_val = with_static_loads(Q_val, validate, normals, contact_force_n, bench)
        groups, m, J, selection = _select_loaded(Q_train, folds, seed, bench, quiet)
    else:
        J = manifold_regressor(nominal_model(Q_train, bench)[0], seed=seed)
        if method != "map":
            m = Method(method, weighting)
        elif kind == "cv":
            m, selection = _select(Q_train, folds, seed, bench, J, quiet)
        elif sigma is None:
            raise PlanecalError(f"a {kind} noise for method map needs its sigma")
        else:
            m = Method("map", "gls", kind, sigma)
    cal = calibrate(Q_train, m, bench, J_manifold=J, groups=groups)
    report = _report(cal, Q_train, Q_val, selection)
    out = Path(out)
    report["urdf"] = str(out)
    report["model"] = model
    if model == "loaded":
        report["joint_groups"] = list(groups)
        report["contact_force_n"] = contact_force_n
    with staged_folder(out.parent) as stage:  # the URDF and compliance.json, or neither
        write_urdf(stage / out.name, cal.result.errors, contact_in_tool=cal.contact_in_tool)
        if model in ("elastic", "loaded"):
            std = dict(zip(cal.result.base.names, cal.result.std))
            doc = compliance_document(cal.model, cal.result.compliance, std)
            report["compliance"] = {a["name"]: a for a in doc["axes"]}
            write_compliance(stage / "compliance.json", cal.model, cal.result.compliance, std)
            report["compliance_json"] = str(out.with_name("compliance.json"))
            report["loads"] = "gravity only (planecal.calib.model.loads): the logs hold no forces"
    _warn_if_worse(report)
    return report


class CalibrationWarning(UserWarning):
    """The calibrated model predicts the held-out logs worse than the nominal one."""


def _warn_if_worse(report: dict) -> None:
    worse = []
    for side in report["chains"]:
        v = report[side]["validation"]
        if v is None:
            continue
        b, a = v["before"]["rms"]["z_mm"], v["after"]["rms"]["z_mm"]
        if a > b:
            worse.append(f"{side} {b:.2f} -> {a:.2f} mm")
    if worse:
        warnings.warn(
            CalibrationWarning(
                "the calibrated model is worse than the nominal one on the held-out logs (RMS z "
                + "; ".join(worse)
                + "): check the logs and the options before using "
                f"{report['urdf']}"
            ),
            stacklevel=3,
        )


def _with_gravity_loads(Q: dict, paths, chains) -> dict:
    """Each chain's (N, 15) postures with the gravity-rule ankle wrench appended (N, 21)."""
    robot = load_pinocchio_model()
    W = gravity_ankle_wrenches(robot, read_chain_configurations(paths, chains, robot))
    return {s: with_wrenches(Q[s], W[s]) for s in Q}


def _fits_bar(total: int, desc: str, quiet: bool):
    """The cross-validation's progress bar on stderr, one tick per fit (gone when done)."""
    return tqdm(
        total=total,
        desc=desc,
        unit="fit",
        file=sys.stderr,
        leave=False,
        disable=True if quiet else None,
    )


def _select_loaded(train, folds, seed, bench, quiet: bool):
    total = family_fits(min(folds, min(len(q) for q in train.values())))
    with _fits_bar(total, "cross-validation (joint groups)", quiet) as bar:
        return select_loaded(train, folds, seed, bench, bar.update)


def _select(train, folds, seed, bench, J, quiet: bool = False) -> tuple[Method, dict]:
    candidates = noise_candidates(NOISE_GRID)
    total = (len(candidates) + 1) * min(folds, min(len(q) for q in train.values()))
    with _fits_bar(total, "cross-validation", quiet) as bar:
        best, baseline, cvs = select_by_cv(
            train, candidates, folds, seed, bench=bench, J_manifold=J, progress=bar.update
        )
    return best, {
        "folds": folds,
        "seed": seed,
        "selected": best.label,
        "baseline": baseline.to_json_dict(),
        "candidates": [cv.to_json_dict(baseline) for cv in cvs],
    }


def _report(cal: LogCalibration, train, val, selection) -> dict:
    res = cal.result
    out: dict = {
        "chains": list(cal.model.chains),
        "method": cal.method.to_json_dict(),
        "method_selection": selection,
        "identification": {
            "n_estimated": res.base.n_base,
            "iterations": res.iterations,
            "converged": res.converged,
            "reason": res.reason,
            "condition_number": res.condition_number,
            "weighting": res.weighting,
        },
    }
    held = cal.residuals(val) if val else {}
    held_y = cal.measure(val) if val else {}
    refit = cal.residuals_table_refitted(val) if val else {}
    for s in cal.model.chains:
        errors = res.errors
        out[s] = {
            "n_postures": {"train": len(train[s]), "validation": len(val[s]) if val else 0},
            "train": {"before": res.residuals_before[s], "after": res.residuals_after[s]},
            "validation": held.get(s),
            "validation_table_refitted": refit.get(s),
            "validation_z_mm": (1e3 * held_y[s][:, 0]).tolist() if s in held_y else None,
            "plane_initialisation": cal.planes[s].to_json_dict(),
            "plane_in_foot_identified": cal.planes[s].plane_in_foot
            @ tilt_error(*errors.plane_terms(f"{s}_plane")),
            "identified": {
                "plane_z_mm": 1e3 * errors.get(f"{s}_plane.z"),
                "plane_roll_deg": float(np.degrees(errors.get(f"{s}_plane.roll"))),
                "plane_pitch_deg": float(np.degrees(errors.get(f"{s}_plane.pitch"))),
                "contact_z_mm": 1e3 * errors.get(f"{s}_contact.z"),
                "contact_roll_deg": float(np.degrees(errors.get(f"{s}_contact.roll"))),
                "contact_pitch_deg": float(np.degrees(errors.get(f"{s}_contact.pitch"))),
            },
        }
    out["errors"] = res.errors.to_json_dict()
    return out
