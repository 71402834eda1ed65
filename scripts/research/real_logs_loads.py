"""Which load-dependent effects the real TALOS logs identify: joint-group compliance under the
static joint torques, the contact force, a compliance prior (issue 25).

    .venv/bin/python scripts/research/real_logs_loads.py [--chains left right] [--json F]

Each candidate model is calibrated per chain on its training log alone, MAP with the noise that
5-fold cross-validation on the training postures picks (`planecal identify`'s protocol); its
cross-validated score (the mean over z, roll, pitch of the CV RMS relative to the nominal
robot's) is what chooses among the models. The held-out log only reports. Torques: RNEA at the
logged whole-body posture under gravity, the hand's contact force along the fitted table normal
and the floor's reactions (`planecal.calib.model.joint_loads`); link = q - c tau.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from planecal.calib.estimation.estimators import (
    Method,  # noqa: E402
    manifold_regressor,  # noqa: E402
)
from planecal.calib.logs.crossval import NOISE_GRID, noise_candidates, select_by_cv  # noqa: E402
from planecal.calib.logs.joint_log import (  # noqa: E402
    LIMIT_TOLERANCE_RAD,
    read_chain_configurations,
    read_chain_postures,
)
from planecal.calib.logs.log_calibration import calibrate, nominal_model  # noqa: E402
from planecal.calib.model.joint_loads import static_loads_batch  # noqa: E402
from planecal.calib.model.loads import gravity_ankle_wrenches  # noqa: E402
from planecal.commands._common import dumps, reference_logs_dir  # noqa: E402
from planecal.models import Bench, load_pinocchio_model  # noqa: E402

# (label, contact force [N] or None for the gravity rule, groups, compliance prior [rad/(N m)])
CANDIDATES = [
    ("geometric", None, None, np.inf),
    ("elastic (hips, gravity rule)", None, (), np.inf),
    ("elastic, 30 N", 30.0, (), np.inf),
    ("+ legs, 30 N", 30.0, ("legs",), np.inf),
    ("+ torso, 30 N", 30.0, ("torso",), np.inf),
    ("+ arm, 30 N", 30.0, ("arm",), np.inf),
    ("+ legs torso, 30 N", 30.0, ("legs", "torso"), np.inf),
    ("+ legs torso arm, 30 N", 30.0, ("legs", "torso", "arm"), np.inf),
    ("+ legs torso arm, 0 N", 0.0, ("legs", "torso", "arm"), np.inf),
    ("+ legs torso arm, 60 N", 60.0, ("legs", "torso", "arm"), np.inf),
    ("per joint, prior 1/3e3", 30.0, ("joints",), 1 / 3e3),
    ("per joint, prior 1/1e4", 30.0, ("joints",), 1e-4),
    ("per joint, prior 1/3e4", 30.0, ("joints",), 1 / 3e4),
    ("per joint, prior 1/1e5", 30.0, ("joints",), 1e-5),
]


def postures(side: str, path: Path, robot, normal, force) -> np.ndarray:
    """(N, 15 | 21 | 36) postures of one log: joints, then the ankle wrench, then torques."""
    Q = read_chain_postures([path], [side], LIMIT_TOLERANCE_RAD)[side]
    if force is None:
        return Q
    Qf = read_chain_configurations([path], [side], robot)[side]
    tau, W = static_loads_batch(robot, Qf, side, Bench().contact_in_tool(side), normal, force)
    return np.hstack([Q, W, tau])


def gravity_postures(side: str, path: Path, robot) -> np.ndarray:
    """(N, 21) postures with the gravity rule's ankle wrench (`identify --model elastic`)."""
    Q = read_chain_postures([path], [side], LIMIT_TOLERANCE_RAD)[side]
    Qf = read_chain_configurations([path], [side], robot)
    return np.hstack([Q, gravity_ankle_wrenches(robot, Qf)[side]])


def run_candidate(train: dict, val: dict, groups, prior, seed=0) -> dict:
    """CV-chosen noise, then the fit on all of ``train`` (side -> postures, one or both
    chains: the torso shared); per side its scores and held-out RMS."""
    bench = Bench()
    groups = groups or ()
    J = manifold_regressor(nominal_model(train, bench, None, groups)[0], seed=seed)
    cands = noise_candidates(NOISE_GRID, Method(compliance_sigma=prior))
    best, baseline, cvs = select_by_cv(
        train, cands, 5, seed, bench=bench, J_manifold=J, groups=groups
    )
    i = cands.index(best)
    cal = calibrate(train, best, bench, None, J, groups)
    std = dict(zip(cal.result.base.names, cal.result.std))
    comp = {n: (c, std.get(n, float("nan"))) for n, c in cal.result.compliance.items()}
    held, y = cal.residuals(val), cal.measure(val)
    out = {}
    for side in train:
        z = 1e3 * y[side][:, 0]
        loo = z - (z.sum() - z) / (len(z) - 1)  # table height re-registered on the other touches
        out[side] = {
            "held_out_z_std_mm": float(z.std()),
            "held_out_z_loo_reregistered_mm": float(np.sqrt(np.mean(loo**2))),
            "held_out_z_mm_each": z.tolist(),
            "noise": best.label,
            "cv_score": cvs[i].score(baseline),
            "cv_z_mm": cvs[i].stats[side]["rms"]["z_mm"],
            "train": cal.result.residuals_after[side]["rms"],
            "held_out": held[side]["after"]["rms"],
            "held_out_mean_z_mm": held[side]["after"]["mean"]["z_mm"],
            "compliance": comp,
        }
    return out


def log_postures(side, which, robot, normal, force, groups) -> np.ndarray:
    """The postures of ``<side>_<which>.csv`` as candidate (force, groups) needs them."""
    path = reference_logs_dir() / f"{side}_{which}.csv"
    if force is None and groups is not None:  # today's elastic: gravity rule
        return gravity_postures(side, path, robot)
    U = postures(side, path, robot, normal, force)
    return U[:, :21] if groups == () and U.shape[1] == 36 else U


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chains", nargs="+", default=["left", "right"])
    ap.add_argument("--together", action="store_true", help="the chains in one fit (torso shared)")
    ap.add_argument("--only", nargs="*", type=int, help="candidate indices")
    ap.add_argument("--seed", type=int, default=0, help="seeds the folds (and the manifold)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    robot = load_pinocchio_model()
    normal = {}
    for side in args.chains:  # the table normal from the training log alone
        Q15 = read_chain_postures(
            [reference_logs_dir() / f"{side}_train.csv"], [side], LIMIT_TOLERANCE_RAD
        )[side]
        normal[side] = nominal_model({side: Q15})[1][side].plane_in_foot[:3, 2]
    fits = [tuple(args.chains)] if args.together else [(s,) for s in args.chains]
    rows = []
    for sides in fits:
        for k, (label, force, groups, prior) in enumerate(CANDIDATES):
            if args.only and k not in args.only:
                continue
            t0 = time.process_time()
            train = {s: log_postures(s, "train", robot, normal[s], force, groups) for s in sides}
            val = {s: log_postures(s, "validation", robot, normal[s], force, groups) for s in sides}
            res = run_candidate(train, val, groups, prior, args.seed)
            cpu = time.process_time() - t0
            for side, r in res.items():
                r.update(chain=side, fit="+".join(sides), model=label, seed=args.seed, cpu_s=cpu)
                rows.append(r)
                print_row(r)
    if args.json:
        args.json.write_text(dumps(rows))


def print_row(r: dict) -> None:
    """One line per chain and candidate."""
    h, t = r["held_out"], r["train"]
    comp = ", ".join(
        f"{n.split('.')[0]} k={1 / c:.0f}" + (f" ({c / s:+.1f} sd)" if s > 0 else "")
        if c > 0
        else f"{n.split('.')[0]} c={c:.2g} ({c / s:+.1f} sd)"
        for n, (c, s) in r["compliance"].items()
    )
    print(
        f"{r['fit']:10} {r['chain']:5} {r['model']:28} cv {r['cv_score']:.3f} "
        f"cvz {r['cv_z_mm']:5.2f} | train z {t['z_mm']:5.2f} | held z {h['z_mm']:5.2f} "
        f"roll {h['roll_deg']:.2f} pitch {h['pitch_deg']:.2f} mean "
        f"{r['held_out_mean_z_mm']:+.1f} std {r['held_out_z_std_mm']:.2f} loo "
        f"{r['held_out_z_loo_reregistered_mm']:.2f} | {r['noise']} | {r['cpu_s']:.0f} s | {comp}",
        flush=True,
    )


if __name__ == "__main__":
    main()
