"""What the real TALOS logs say about the effects that scatter contact to contact (issue 25).

    .venv/bin/python scripts/research/scatter_candidates.py [--json out.json]

Each chain's training log calibrated with ``plane`` (table and contact frame only), ``map``
(geometric) and ``map`` with the elastic model (hip flexibility), at the noise the
cross-validation picks on the real logs (encoder 0.2 deg left, 0.4 deg right); then the
training z residual [mm] of each posture tested against each candidate's signature, by the
R^2 of a least-squares fit and its permutation p-value (500 shuffles, seeded):

- encoder cyclic error: ``sin q_j, cos q_j`` of each chain joint (the smallest p of 15 joints,
  so about 15 tests: p < 0.003 is what a 5 % family-wise level needs);
- table flatness: the contact's place on the table in the fitted plane frame, linear
  ``x, y`` and quadratic ``x, y, x^2, y^2, x y``; and across the two chains, the correlation of
  the residual per table spot (the spots are marked on the table, so a table's shape is the
  same at the same spot for both chains);
- load: the gravity-rule ankle wrench ``Fz, Mx, My`` of the chain's sole;
- repeatability: the residuals of a spot touched twice, and how far apart the two postures
  are.

The right chain and the held-out logs are read to check, never to set a value.
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from planecal.calib.estimation.estimators import Method  # noqa: E402
from planecal.calib.logs.joint_log import (  # noqa: E402
    LIMIT_TOLERANCE_RAD,
    read_chain_configurations,
    read_chain_postures,
    read_joint_log,
)
from planecal.calib.logs.log_calibration import calibrate  # noqa: E402
from planecal.calib.model.elastic import with_wrenches  # noqa: E402
from planecal.calib.model.loads import gravity_ankle_wrenches  # noqa: E402
from planecal.commands._common import reference_logs_dir  # noqa: E402
from planecal.models import load_pinocchio_model  # noqa: E402
from planecal.models.lie import inverse  # noqa: E402

NOISE_DEG = {"left": 0.2, "right": 0.4}
"""The encoder noise the 5-fold cross-validation picks on each chain's real training log."""


def r2(X: np.ndarray, y: np.ndarray) -> float:
    """R^2 of the least-squares fit of ``y`` on ``X`` and a constant."""
    X = np.column_stack([np.ones(len(y)), X])
    e = y - X @ np.linalg.lstsq(X, y, rcond=None)[0]
    return float(1 - e @ e / ((y - y.mean()) @ (y - y.mean())))


def permutation_test(X, y, rng, n: int = 500) -> tuple[float, float]:
    """(R^2, permutation p-value)."""
    r = r2(X, y)
    hits = sum(r2(X, rng.permutation(y)) >= r for _ in range(n))
    return r, (hits + 1) / (n + 1)


def spots(path) -> list[int]:
    """The table spot (``table/contact_NN``) of each row."""
    return [
        int(next(c for c in m if c.startswith("table/")).split("_")[-1])
        for m in read_joint_log(path).metadata
    ]


def cyclic_error_size(side: str, amplitude_deg: float, draws: int = 200) -> float:
    """RMS [mm] over the real training postures and ``draws`` random phase sets of the contact
    height change that a once-per-revolution encoder error of ``amplitude_deg`` on every chain
    joint makes (the nominal chain, its plane fitted to the log: kinematics only)."""
    from planecal.calib.logs.plane_fit import fit_plane
    from planecal.calib.model.kinematics import ChainModel
    from planecal.models import Bench

    R, robot, bench = reference_logs_dir(), load_pinocchio_model(), Bench()
    Q = read_chain_postures([R / f"{side}_train.csv"], [side], LIMIT_TOLERANCE_RAD)[side]
    guess = ChainModel(side, bench.plane_in_foot(side), bench.contact_in_tool(side), robot)
    plane = fit_plane(guess, Q).plane_in_foot
    cm = ChainModel(side, plane, bench.contact_in_tool(side), robot)
    P = inverse(plane)
    z0 = np.array([(P @ cm.foot_to_contact(q))[2, 3] for q in Q])
    rng = np.random.default_rng(1)
    A = np.radians(amplitude_deg)
    dz = []
    for _ in range(draws):
        phase = rng.uniform(0, 2 * np.pi, Q.shape[1])
        z = np.array([(P @ cm.foot_to_contact(q + A * np.sin(q + phase)))[2, 3] for q in Q])
        dz.append(z - z0)
    return float(1e3 * np.sqrt(np.mean(np.square(dz))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json")
    a = ap.parse_args()
    R, robot, rng = reference_logs_dir(), load_pinocchio_model(), np.random.default_rng(0)
    out: dict = {}
    by_spot: dict = {}
    for side in ("left", "right"):
        sig = np.radians(NOISE_DEG[side])
        data = {}
        for role in ("train", "validation"):
            f = R / f"{side}_{role}.csv"
            Q = read_chain_postures([f], [side], LIMIT_TOLERANCE_RAD)[side]
            W = gravity_ankle_wrenches(robot, read_chain_configurations([f], [side], robot))
            data[role] = (f, Q, with_wrenches(Q, W[side]), W[side])
        f, Q, Qe, W = data["train"]
        for label, elastic, m in (
            ("plane", False, Method("plane")),
            ("map", False, Method("map", "gls", "encoder", sig)),
            ("elastic", True, Method("map", "gls", "encoder", sig)),
        ):
            X = Qe if elastic else Q
            cal = calibrate({side: X}, m)
            y = 1e3 * cal.measure({side: X})[side][:, 0]
            cm = cal.model.chain(side)
            P = inverse(cm.plane_in_foot)
            xy = np.array([(P @ cm.foot_to_contact(x))[:2, 3] for x in X])
            joints = sorted(
                (
                    permutation_test(np.column_stack([np.sin(Q[:, j]), np.cos(Q[:, j])]), y, rng)[
                        ::-1
                    ]
                    + (name.replace("_joint", ""),)
                    for j, name in enumerate(cm.joint_names)
                ),
            )
            row = {
                "train_z_rms_mm": float(np.sqrt(np.mean(y**2))),
                "cyclic_best_joints": [{"joint": n, "r2": r, "p": p} for p, r, n in joints[:3]],
                "table_xy": permutation_test(xy, y, rng),
                "table_quadratic": permutation_test(
                    np.column_stack([xy, xy**2, xy[:, 0] * xy[:, 1]]), y, rng
                ),
                "ankle_wrench": permutation_test(W[:, 2:5], y, rng),
            }
            s = spots(f)
            twice = {k for k in s if s.count(k) > 1}
            row["repeated_spots"] = {
                str(k): {
                    "z_mm": [float(y[i]) for i in range(len(s)) if s[i] == k],
                    "max_joint_difference_deg": float(
                        np.degrees(np.ptp(Q[[i for i in range(len(s)) if s[i] == k]], axis=0)).max()
                    ),
                }
                for k in sorted(twice)
            }
            out[f"{side}_{label}"] = row
            if label != "plane":
                yv = 1e3 * cal.measure({side: data["validation"][2 if elastic else 1]})[side][:, 0]
                for role, yy in (("train", y), ("validation", yv)):
                    d: dict[int, list[float]] = {}
                    for k, v in zip(spots(data[role][0]), yy):
                        d.setdefault(k, []).append(float(v))
                    by_spot[(side, label, role)] = {k: float(np.mean(v)) for k, v in d.items()}
            print(
                f"{side:<5} {label:<8} train z RMS {row['train_z_rms_mm']:5.2f} mm | cyclic best "
                + ", ".join(f"{n} R2 {r:.2f} p {p:.3f}" for p, r, n in joints[:2])
                + " | table xy R2 {:.2f} p {:.3f}, quadratic R2 {:.2f} p {:.3f}".format(
                    *row["table_xy"], *row["table_quadratic"]
                )
                + " | ankle wrench R2 {:.2f} p {:.3f}".format(*row["ankle_wrench"])
            )
            for k, v in row["repeated_spots"].items():
                print(
                    f"      spot {k} twice: z {v['z_mm'][0]:+.2f} / {v['z_mm'][1]:+.2f} mm, "
                    f"postures up to {v['max_joint_difference_deg']:.2f} deg apart"
                )
    out["spot_correlation_between_chains"] = {}
    for label in ("map", "elastic"):
        for role in ("train", "validation"):
            L, Rr = by_spot[("left", label, role)], by_spot[("right", label, role)]
            common = sorted(set(L) & set(Rr))
            r = float(np.corrcoef([L[k] for k in common], [Rr[k] for k in common])[0, 1])
            out["spot_correlation_between_chains"][f"{label}_{role}"] = {
                "spots": common,
                "r": r,
            }
            print(f"spot residuals left vs right, {label} {role}: {len(common)} spots, r = {r:.2f}")
    for side in ("left", "right"):
        out[f"{side}_cyclic_0.0083deg_z_rms_mm"] = size = cyclic_error_size(side, 0.0083)
        print(
            f"{side}: a once-per-revolution encoder error of 0.0083 deg (Harmonic Drive's 1 "
            f"arcmin peak to peak) on every chain joint moves the contact by {size:.3f} mm RMS"
        )
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
