"""report.json: the campaign's numbers in one file, with the keys other tools rely on."""

from __future__ import annotations

import os
import platform

import numpy as np

from planecal.calib import GeometricErrors
from planecal.campaign.predicted_accuracy import predicted_vs_achieved
from planecal.campaign.run import Campaign, scenario_dict
from planecal.models import CHAIN_NAMES, Bench
from planecal.models.lie import tilt_error

_ZRP = ("z_mm", "roll_deg", "pitch_deg")


def versions() -> dict:
    import casadi
    import mujoco
    import pinocchio
    import rerun
    import scipy

    import planecal

    return {"planecal": planecal.__version__, "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "mujoco": mujoco.__version__,
            "pinocchio": pinocchio.__version__, "casadi": casadi.__version__,
            "rerun": rerun.__version__, "machine": f"{platform.machine()} {platform.system()}"}


def plane_in_sole(bench: Bench, models: dict[str, GeometricErrors]) -> dict:
    """4x4 table plane in each chain's sole frame, as each model believes it."""
    return {side: {label: (bench.plane_in_foot(side)
                           @ tilt_error(*e.plane_terms(f"{side}_plane"))).tolist()
                   for label, e in models.items()} for side in CHAIN_NAMES}


def build_report(c: Campaign) -> dict:
    r = c.results
    ident = r["identification"].result
    touch = r["validation"].touch
    models = c.belief_models()
    validation = {}
    for label in ("nominal", "calibrated", "truth_floor"):
        v = touch[label]
        validation[label] = {**(v.get("mean_abs") or dict.fromkeys(_ZRP)), "n": v["n"],
                             "failed": v["failed"], "rms": v.get("rms")}
    nom, cal, flo = (validation[k]["z_mm"] for k in ("nominal", "calibrated", "truth_floor"))
    validation["z_improvement"] = nom / cal if nom and cal else None
    validation["z_over_truth_floor"] = cal / flo if cal and flo else None
    validation["attempted"], validation["held_by_all"] = touch["attempted"], touch["held_by_all"]
    pred = touch.get("prediction", {})
    validation["prediction"] = {k: {**(v.get("mean_abs") or dict.fromkeys(_ZRP)), "n": v["n"]}
                                for k, v in pred.items()}
    if pred:
        pn, pc = (validation["prediction"][k]["z_mm"] for k in ("nominal", "calibrated"))
        validation["prediction"]["z_improvement"] = pn / pc if pn and pc else None
    validation["predicted"] = predicted_vs_achieved(c)
    validation["pose6d"] = r["validation"].pose6d
    stage_s = {k: v for k, v in c.timings.items() if k != "total_this_run"}
    return {
        "scenario": {"name": c.sc.name, "path": str(c.sc.path), "description": c.sc.description,
                     "tables": scenario_dict(c.sc)},
        "seed": c.seed,
        "versions": versions(),
        "identifiability": r["identifiability"].to_json_dict(),
        "selection": r["selection"].to_json_dict(),
        "pool": r["pool"].to_json_dict(),
        "experiment": r["experiment"].summary,
        "identification": {
            "before": {k: ident["residuals"]["before"]["all"]["rms"][k] for k in _ZRP},
            "after": {k: ident["residuals"]["after"]["all"]["rms"][k] for k in _ZRP},
            "per_chain": {s: {"before": ident["residuals"]["before"][s],
                              "after": ident["residuals"]["after"][s]}
                          for s in CHAIN_NAMES if s in ident["residuals"]["after"]},
            "n_used": len(r["identification"].used),
            "rejected": r["identification"].rejected,
            **{k: ident[k] for k in ("n_base", "weighting", "iterations", "converged", "reason",
                                     "condition_number", "chi2_per_dof")},
            "estimator": ident.get("estimator", "levenberg_marquardt"),
            "model": ident.get("model", "geometric"),
            "covariance_check": ident.get("covariance_check"),
            **{k: ident[k] for k in ("compliance", "compliance_test") if k in ident},
        },
        "validation": validation,
        "recovery": r["identification"].recovery,
        "plane_in_sole": plane_in_sole(c.bench, {"nominal": models["nominal"],
                                                 "truth": models["truth"],
                                                 "identified": models["calibrated"]}),
        "timings_s": {**stage_s, "total": float(sum(stage_s.values())),
                      "this_run": c.timings.get("total_this_run")},
        "run": {"workers": c.workers, "cpu_count": os.cpu_count()},
    }
