"""``planecal identify --model loaded``: joint-group compliance chosen by cross-validation.

The loaded model (`planecal.calib.model.loaded`) adds to the hips' flexibility a compliance per
group of joints, each joint turning by ``-c tau`` under its static torque at the logged posture
(`planecal.calib.model.joint_loads`: gravity, the hand's contact force along the table normal
fitted to the training logs, the floor's reactions). Which groups, the prior on per-joint
compliances and the MAP noise are chosen together by K-fold cross-validation on the training
logs alone (`LOADED_FAMILY` x `planecal.calib.logs.crossval.NOISE_GRID`); the held-out logs only
report.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from planecal.calib.estimation.estimators import Method, manifold_regressor
from planecal.calib.logs.crossval import NOISE_GRID, noise_candidates, select_by_cv
from planecal.calib.logs.joint_log import read_chain_configurations
from planecal.calib.logs.log_calibration import nominal_model
from planecal.calib.model.joint_loads import static_loads_batch
from planecal.calib.model.loaded import with_torques
from planecal.models import Bench, load_pinocchio_model

CONTACT_FORCE_N = 30.0
"""Normal force of the hand on the table while recording [N]: LAAS's supervisor's set point as
issue 25 reports it (not verified in a public source)."""
LOADED_FAMILY: tuple[tuple[tuple[str, ...], float], ...] = (
    ((), float("inf")),
    (("legs",), float("inf")),
    (("torso",), float("inf")),
    (("arm",), float("inf")),
    (("legs", "torso"), float("inf")),
    (("legs", "torso", "arm"), float("inf")),
    (("joints",), 1 / 3e3),
    (("joints",), 1e-4),
    (("joints",), 1 / 3e4),
)
"""(joint groups, prior std of their compliances [rad/(N m)]) the cross-validation chooses from:
the hips alone, the chain's leg, the torso, the arm and their unions with a flat prior each, or
every joint its own compliance under a prior (a stiffness scale of 3e3, 1e4, 3e4 N m/rad)."""


def with_static_loads(
    Q: dict[str, np.ndarray],
    paths: Sequence[Path],
    normals: dict[str, np.ndarray],
    contact_force_n: float = CONTACT_FORCE_N,
    bench: Bench | None = None,
) -> dict[str, np.ndarray]:
    """Each chain's (N, 15) postures with its ankle wrench and joint torques appended (N, 36)."""
    bench = bench or Bench()
    robot = load_pinocchio_model()
    Qf = read_chain_configurations(paths, list(Q), robot)
    out = {}
    for s, q in Q.items():
        tau, W = static_loads_batch(
            robot, Qf[s], s, bench.contact_in_tool(s), normals[s], contact_force_n
        )
        out[s] = with_torques(np.hstack([q, W]), tau)
    return out


def table_normals(Q: dict[str, np.ndarray], bench: Bench | None = None) -> dict[str, np.ndarray]:
    """Each chain's table normal in its sole frame, from the plane fitted to its postures."""
    planes = nominal_model({s: q[:, :15] for s, q in Q.items()}, bench)[1]
    return {s: p.plane_in_foot[:3, 2] for s, p in planes.items()}


def select_loaded(
    train: dict[str, np.ndarray],
    folds: int,
    seed: int,
    bench: Bench,
    progress: Callable[[], None] | None = None,
) -> tuple[tuple[str, ...], Method, np.ndarray, dict]:
    """The (groups, MAP method) of `LOADED_FAMILY` x noise grid with the best CV score.

    Returns:
        (groups, method, the manifold regressor of its model, the selection's report entry).
    """
    best = None
    report = []
    for groups, prior in LOADED_FAMILY:
        J = manifold_regressor(nominal_model(train, bench, None, groups)[0], seed=seed)
        cands = noise_candidates(NOISE_GRID, Method(compliance_sigma=prior))
        m, baseline, cvs = select_by_cv(
            train, cands, folds, seed, bench=bench, J_manifold=J, groups=groups, progress=progress
        )
        score = cvs[cands.index(m)].score(baseline)
        report.append({"groups": list(groups), "method": m.label, "score": score})
        if best is None or score < best[0]:
            best = (score, groups, m, J)
    assert best is not None
    _, groups, m, J = best
    return (
        groups,
        m,
        J,
        {
            "folds": folds,
            "seed": seed,
            "groups": list(groups),
            "selected": m.label,
            "candidates": report,
        },
    )


def family_fits(folds: int) -> int:
    """Calibrations `select_loaded` makes (for a progress bar)."""
    return len(LOADED_FAMILY) * (len(NOISE_GRID) + 1) * folds
