"""The fitted compliance as people read it and as ``compliance.json`` stores it."""

from __future__ import annotations

import numpy as np

COMPLIANCE_FORMAT = "planecal-compliance/1"


def stiffness_summary(
    compliance_rad_per_nm: float, std_rad_per_nm: float, truth_nm_per_rad: float | None = None
) -> dict:
    """One axis as people read it: stiffness k = 1 / c [N m/rad] and its std, first order
    (std_k = std_c / c^2); both None for a compliance <= 0 (rigid, or not resolved: the
    compliance and its std say how far from zero it is)."""
    c, sc = float(compliance_rad_per_nm), float(std_rad_per_nm)
    soft = c > 0
    out = {
        "compliance_rad_per_nm": c,
        "compliance_std_rad_per_nm": sc,
        "estimate_nm_per_rad": 1.0 / c if soft else None,
        "std_nm_per_rad": sc / c**2 if soft and np.isfinite(sc) else None,
        "compliance_over_std": c / sc if sc > 0 else None,
    }
    if truth_nm_per_rad is not None:
        out["truth_nm_per_rad"] = float(truth_nm_per_rad)
    return out


def compliance_document(
    model, compliance: dict[str, float], std: dict[str, float] | None = None
) -> dict:
    """The content of ``compliance.json``: what the URDF cannot hold (see `write_compliance`)."""
    axes = []
    seen: set[str] = set()
    for side, cm in model.chains.items():
        for a in getattr(cm, "axes", ()):
            c = float(compliance[a.parameter])
            summary = stiffness_summary(c, (std or {}).get(a.parameter, float("nan")))
            entry = {
                "name": a.name,
                "side": side,
                "kind": "hip_flex" if a.hip_flex else "joint",
                "joint": a.joint,
                "axis": "xyz"[a.axis],
                **{k: (v if v is None or np.isfinite(v) else None) for k, v in summary.items()},
            }
            axes.append(entry)
        for g in getattr(cm, "groups", ()):  # a loaded model's joint groups
            if g.parameter in seen:
                continue  # the torso's, shared by two chains
            seen.add(g.parameter)
            c = float(compliance[g.parameter])
            summary = stiffness_summary(c, (std or {}).get(g.parameter, float("nan")))
            axes.append(
                {
                    "name": g.name,
                    "side": side,
                    "kind": "joint_group",
                    "joints": list(g.joints),
                    **{k: (v if v is None or np.isfinite(v) else None) for k, v in summary.items()},
                }
            )
    return {
        "format": COMPLIANCE_FORMAT,
        "description": (
            "Compliant axes of the calibrated TALOS, beside calibrated.urdf (a URDF cannot hold "
            "them). Deflection d = c * tau [rad], tau the static moment [N m] about the axis of "
            "everything on the foot side of it (ankle wrench carried up the leg plus the leg "
            "links' gravity). kind 'hip_flex': a passive rotation about the given axis of the "
            "hip yaw joint's (calibrated) origin frame, inserted before that joint, pelvis-side "
            "axis first (y then x, as Gepetto/flex-joints); kind 'joint': added to the joint's "
            "own angle; kind 'joint_group': each of its joints' link turns by -c * tau from "
            "what its encoder reads, tau the joint's static torque [N m] (RNEA under gravity, "
            "the hand's contact force and the floor's reactions, planecal.calib.model."
            "joint_loads). stiffness k = 1/c [N m/rad]."
        ),
        "axes": axes,
    }


def write_compliance(
    path, model, compliance: dict[str, float], std: dict[str, float] | None = None
):
    """Write ``compliance.json`` atomically; returns its path."""
    import json
    from pathlib import Path

    from planecal.core.atomic import atomic_write_text

    path = Path(path)
    atomic_write_text(path, json.dumps(compliance_document(model, compliance, std), indent=1))
    return path
