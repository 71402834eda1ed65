"""Validation against the truth: what the robot really does with each model, and what one plane
cannot see.

Touch validation (the paper's cross-validation, in simulation): unseen pool postures per chain,
each planned three times to put the contact frame on the table, with the nominal, the
calibrated and the true chain model (each with its own table plane), then held under position
control with the table's collisions off; MuJoCo gives the true height and tilt of the contact
frame against the true table (the chain's joints driven to their plan: `hold_tracking`). The
true model's errors are the floor left by servo tracking, encoder noise and compliance. Each
hold also gives the model's *prediction* error: where the model puts the contact frame from the
averaged encoders of the held posture, minus where it truly is (the paper's cross-validation
residual, without the servo's tracking error).

6D validation: the full foot -> contact pose of the nominal and calibrated models against the
truth on random in-limit postures, per axis of the foot frame: a plane measures z, roll and
pitch; x, y and yaw stay as wrong as the nominal model's (they are not identifiable).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from planecal.calib import GeometricErrors, PlaneContactModel, random_postures
from planecal.calib.estimation.residuals import COMPONENTS, to_display_units
from planecal.campaign.experiment import contact_seed, goal_of, stand_seeded, stored
from planecal.campaign.tracking import TRACKING_LIMIT_RAD, LoadedChain, hold_tracking
from planecal.campaign.workdir import WorkDir

LABELS = ("nominal", "calibrated", "truth")


MAX_ATTEMPTS_FACTOR = 4.0
"""Validation rows tried per chain at most, as a multiple of the postures wanted."""


def touch_validation(players, rows: dict[str, list[int]],
                     models: dict[str, GeometricErrors], work: WorkDir, seed: int, key: str,
                     wanted: int, max_attempts_factor: float = MAX_ATTEMPTS_FACTOR,
                     progress: Callable[[str], None] | None = None,
                     compliance: dict[str, dict[str, float]] | None = None) -> dict:
    """Plan and hold validation postures with each model; true z, roll, pitch errors.

    Each chain goes down its (seeded, unseen) rows until ``wanted`` postures were held with
    all three models, or ``max_attempts_factor * wanted`` were tried: a posture the robot
    cannot hold (balance, self-collision) is replaced by the next, as an experimenter would;
    every attempt is recorded and counted in ``failed``. The holds are played on ``players``
    (`planecal.campaign.workers.Players`) in batches, every chain's at once: first ``wanted``
    rows per chain, then as many more as postures are still missing. A batch never holds more
    rows than the chain still needs, so the rows tried are the ones going down the list one
    at a time would try, whatever the number of workers.

    Planning "with a model" means: a whole-body posture (nominal whole-body IK: legs, balance,
    both soles) whose contact frame the model's chain (sole -> contact, with its own table
    plane and contact frame) puts exactly on the table at the target. Only the chain is taken
    from the model: a single plane identifies sole -> hand, not how the two legs close their
    loop, so a calibrated URDF is no whole-body planning model.

    Args:
        players: the controllers (nominal planning model) on the true scene.
        models: label ("nominal", "calibrated", "truth") -> the errors that model believes in.
        rows: side -> unseen pool rows, in the order to try them.
        compliance: label -> compliance values [rad/(N m)] of the labels that are elastic
            models (`planecal.calib.model.elastic`): those plan and predict with the deflection
            of the ankle wrench measured at the previous hold (`LoadedChain`).
    Returns:
        {"nominal" | "calibrated" | "truth_floor": {"mean_abs", "rms", "max_abs": {...}, "n",
         "failed"}, "prediction": {the same for the prediction errors}, "attempted",
         "held_by_all", "postures": [...]}, z in mm, roll and pitch in deg; the statistics are
        over the ``held_by_all`` postures that all three models held.
    """
    compliance = compliance or {}
    sides = list(rows)
    cap = {s: int(max_attempts_factor * wanted) for s in sides}
    per_side: dict[str, list[dict]] = {s: [] for s in sides}
    held = dict.fromkeys(sides, 0)

    def next_batch(side: str) -> list[int]:
        n = min(wanted - held[side], cap[side] - len(per_side[side]))
        start = len(per_side[side])
        return [int(r) for r in rows[side][start:start + max(0, n)]]

    batch = {s: next_batch(s) for s in sides}
    while any(batch.values()):
        todo = [(s, row) for s in sides for row in batch[s]]
        done = {(s, row): stored(work, f"validation/{s}_{row:05d}.json", key)
                for s, row in todo}
        jobs = [("hold", s, row, label, dict(errors.values), seed, compliance.get(label))
                for s, row in todo if done[(s, row)] is None for label, errors in models.items()]
        results = players.run(jobs)
        for side, row in todo:
            rec = done[(side, row)]
            if rec is None:
                rec = {"key": key, "side": side, "row": row}
                for label in models:
                    rec[label] = next(results)
                work.write_json(f"validation/{side}_{row:05d}.json", rec)
            per_side[side].append(rec)
            held[side] += all(rec[label]["ok"] for label in models)
            if progress:
                progress(f"{side} {row} ({held[side]}/{wanted} held)")
        batch = {s: next_batch(s) for s in sides}
    records = [r for s in sides for r in per_side[s]]
    out = {"postures": [{k: v for k, v in r.items() if k != "key"} for r in records]}
    paired = [r for r in records if all(r[label]["ok"] for label in LABELS)]
    out["attempted"], out["held_by_all"] = len(records), len(paired)
    for label in LABELS:  # over the postures all three models held: a paired comparison
        name = "truth_floor" if label == "truth" else label
        failed = sum(not r[label]["ok"] for r in records)
        out[name] = _stats(np.array([r[label]["z_roll_pitch_error"] for r in paired]), failed)
        out.setdefault("prediction", {})[name] = _stats(
            np.array([r[label]["prediction_error"] for r in paired]), failed)
    return out


def certified_route(robot, side: str, q_goal: np.ndarray, limits) -> tuple:
    """(posture, duration) waypoints of the contact motion to ``q_goal`` the pool certified,
    the transfer posture last (empty when there is none: the hold then goes straight)."""
    from planecal import sim

    plan = sim.motion_planner(robot, sim.ContactOptions(), limits).plan(side, q_goal)
    if not isinstance(plan, sim.ContactMotion):
        return ()
    return tuple(zip(plan.waypoints, plan.durations_s))


def hold_posture(robot, chain_model, pool, side: str, row: int, errors: GeometricErrors,
                 seed: int, via: tuple = (), elastic=None, compliance=None) -> dict:
    """Pool row ``row`` planned with a model's chain (``errors``) and held from the standing
    robot with the row's own noise stream (the same for the three models: a paired test),
    reached through ``via`` (the row's `certified_route`, the same for the three models). With
    ``compliance`` (an elastic model's values), the plan and the prediction carry the
    deflection of the ankle wrench last measured (`LoadedChain`, ``elastic``: the elastic
    chain models)."""
    stand_seeded(robot, contact_seed(seed + 1, side, row))
    q_row = goal_of(robot, pool, row)
    theta = errors.chain_theta(side)
    if compliance is not None:
        ecm = elastic.chains[side]
        chain_model = LoadedChain(ecm, side, robot.ankle_wrench(side))
        theta = np.r_[theta, [compliance[n] for n in ecm.compliance_names]]
    m, detail, holds, err = hold_tracking(robot, chain_model, side, q_row, theta, via)
    if m is None:
        return {"ok": False, "reason": "unreachable", "detail": detail}
    if not m.ok:
        return {"ok": False, "reason": m.reason, "detail": m.detail}
    if err > TRACKING_LIMIT_RAD:
        return {"ok": False, "reason": "tracking", "holds": holds,
                "detail": f"the chain's joints stay {1e3 * err:.2f} mrad from the plan"}
    true_zrp = np.asarray(m.z_roll_pitch[side])
    if compliance is not None:
        chain_model.observe(m)  # predict at the held posture's own load
    predicted = chain_model.measure(m.q_chain[side][None], theta)[0]
    return {"ok": True, "z_roll_pitch_error": to_display_units(true_zrp[None])[0].tolist(),
            "holds": holds, "tracking_error_mrad": 1e3 * err,
            "prediction_error": to_display_units((predicted - true_zrp)[None])[0].tolist(),
            "q_held": m.joint_encoders,
            "ankle_wrenches": None if m.ankle_wrenches is None else
            {s: np.asarray(w).tolist() for s, w in m.ankle_wrenches.items()}}


def _stats(errs: np.ndarray, failed: int) -> dict:
    if errs.size == 0:
        return {"n": 0, "failed": failed}
    return {"n": int(len(errs)), "failed": failed,
            "mean_abs": dict(zip(COMPONENTS, np.mean(np.abs(errs), axis=0).tolist())),
            "rms": dict(zip(COMPONENTS, np.sqrt(np.mean(errs**2, axis=0)).tolist())),
            "max_abs": dict(zip(COMPONENTS, np.max(np.abs(errs), axis=0).tolist()))}


AXES_6D = ("x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg")


def pose6d_validation(model: PlaneContactModel, models: dict[str, GeometricErrors],
                      n_per_chain: int, seed: int) -> dict:
    """RMS per foot-frame axis of the foot -> contact pose error of each model against the truth.

    Returns:
        {side: {"nominal" | "calibrated": {"rms": {x_mm, y_mm, z_mm, rx_deg, ry_deg, rz_deg},
        "position_mm_mean", "rotation_deg_mean"}}, "postures_per_chain": n}
    """
    post = random_postures(model, n_per_chain, seed)
    truth = models["truth"]
    out: dict = {"postures_per_chain": n_per_chain}
    for side, Q in post.items():
        cm = model.chains[side]
        T_true = [cm.foot_to_contact(q, truth.chain_theta(side)) for q in Q]
        out[side] = {}
        for label in ("nominal", "calibrated"):
            theta = models[label].chain_theta(side)
            e = []
            for q, Tt in zip(Q, T_true):
                Tm = cm.foot_to_contact(q, theta)
                dp = 1e3 * (Tm[:3, 3] - Tt[:3, 3])
                dr = np.degrees(pin.log3(Tm[:3, :3] @ Tt[:3, :3].T))
                e.append(np.r_[dp, dr])
            e = np.array(e)
            out[side][label] = {
                "rms": dict(zip(AXES_6D, np.sqrt(np.mean(e**2, axis=0)).tolist())),
                "position_mm_mean": float(np.mean(np.linalg.norm(e[:, :3], axis=1))),
                "rotation_deg_mean": float(np.mean(np.linalg.norm(e[:, 3:], axis=1)))}
    return out


def unseen_rows(pool, played: dict[str, list[int]], seed: int) -> dict[str, list[int]]:
    """Every pool row of each chain that was not played, in a seeded random order."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
    return {side: rng.permutation(np.setdiff1d(pool.rows_of(side), rows)).tolist()
            for side, rows in played.items()}

