"""The validation stage, against the truth: what the robot really does with each model, and
what one plane cannot see.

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

import warnings
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from planecal.calib import GeometricErrors, PlaneContactModel, build_model, random_postures
from planecal.calib.estimation.plane_error import PlaneError
from planecal.calib.estimation.residuals import to_display_units
from planecal.campaign.folder import CampaignFolder
from planecal.campaign.integrity import CorruptRecord, CorruptWarning
from planecal.campaign.results import (
    Hold,
    ModelStats,
    TouchValidation,
    ValidationRecord,
    ValidationResult,
)
from planecal.campaign.results.validation import LABELS, STAT_NAMES, Pose6D, PoseErrors
from planecal.campaign.stages.context import StageContext
from planecal.campaign.stages.experiment import contact_seed, goal_of, stand_seeded
from planecal.campaign.stages.identification import belief_compliance
from planecal.campaign.tracking import TRACKING_LIMIT_RAD, LoadedChain, hold_tracking
from planecal.campaign.workdir import WorkDir

MAX_ATTEMPTS_FACTOR = 4.0
"""Validation rows tried per chain at most, as a multiple of the postures wanted."""


def touch_validation(
    players,
    rows: dict[str, list[int]],
    models: dict[str, GeometricErrors],
    work: WorkDir,
    seed: int,
    key: str,
    wanted: int,
    max_attempts_factor: float = MAX_ATTEMPTS_FACTOR,
    progress: Callable[[str], None] | None = None,
    compliance: dict[str, dict[str, float]] | None = None,
) -> TouchValidation:
    """Plan and hold validation postures with each model; true z, roll, pitch errors.

    Each chain goes down its (seeded, unseen) rows until ``wanted`` postures were held with
    all three models, or ``max_attempts_factor * wanted`` were tried: a posture the robot
    cannot hold (balance, self-collision) is replaced by the next, as an experimenter would;
    every attempt is recorded and counted in ``failed``. The holds are played on ``players``
    (`planecal.campaign.workers.Players`, one job per row and its three models) in batches,
    every chain's at once: first ``wanted``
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
        rows: side -> unseen pool rows, in the order to try them.
        models: label ("nominal", "calibrated", "truth") -> the errors that model believes in.
        work: the campaign's work directory: each posture's record goes to validation/.
        seed: the campaign's seed (each row's hold noise stream derives from it).
        key: fingerprint of the stage's inputs: a posture already held with it is reused.
        wanted: postures per chain to be held by all three models.
        max_attempts_factor: at most this many times ``wanted`` rows tried per chain.
        progress: called with a one-line label after each posture (None: silent).
        compliance: label -> compliance values [rad/(N m)] of the labels that are elastic
            models (`planecal.calib.model.elastic`): those plan and predict with the deflection
            of the ankle wrench measured at the previous hold (`LoadedChain`).

    Returns:
        Every posture tried, and per model ("nominal", "calibrated", "truth_floor") the
        statistics of its true errors and of its prediction errors (z in mm, roll and pitch in
        deg) over the ``held_by_all`` postures that all three models held.
    """
    compliance = compliance or {}
    folder = CampaignFolder(work.root)
    sides = list(rows)
    cap = {s: int(max_attempts_factor * wanted) for s in sides}
    per_side: dict[str, list[ValidationRecord]] = {s: [] for s in sides}
    held = dict.fromkeys(sides, 0)

    def next_batch(side: str) -> list[int]:
        n = min(wanted - held[side], cap[side] - len(per_side[side]))
        start = len(per_side[side])
        return [int(r) for r in rows[side][start : start + max(0, n)]]

    batch = {s: next_batch(s) for s in sides}
    while any(batch.values()):
        todo = [(s, row) for s in sides for row in batch[s]]
        done = {(s, row): _stored_hold(folder, s, row, key) for s, row in todo}
        held_models = [
            (label, dict(errors.values), compliance.get(label)) for label, errors in models.items()
        ]
        jobs = [  # one job per row: its route is certified once, whatever the worker count
            ("holds", s, row, held_models, seed) for s, row in todo if done[(s, row)] is None
        ]
        results = players.run(jobs)
        for side, row in todo:
            rec = done[(side, row)]
            if rec is None:
                rec = ValidationRecord(side, row, dict(zip(models, next(results))), key)
                work.write_record(f"validation/{side}_{row:05d}.json", rec.to_json_dict())
            per_side[side].append(rec)
            held[side] += rec.held_by_all(models)
            if progress:
                progress(f"{side} {row} ({held[side]}/{wanted} held)")
        batch = {s: next_batch(s) for s in sides}
    records = [r for s in sides for r in per_side[s]]
    paired = [r for r in records if r.held_by_all()]
    touch, prediction = {}, {}
    for label in LABELS:  # over the postures all three models held: a paired comparison
        name = STAT_NAMES[label]
        failed = sum(not r.holds[label].ok for r in records)
        touch[name] = _stats(np.array([r.holds[label].z_roll_pitch_error for r in paired]), failed)
        prediction[name] = _stats(
            np.array([r.holds[label].prediction_error for r in paired]), failed
        )
    return TouchValidation(records, len(records), len(paired), touch, prediction)


def _stored_hold(folder: CampaignFolder, side: str, row: int, key: str) -> ValidationRecord | None:
    """The posture already held from inputs ``key``; None: to be held (a corrupt record with
    a `CorruptWarning` naming the file)."""
    try:
        return folder.held(side, row, key)
    except CorruptRecord as e:
        warnings.warn(
            CorruptWarning(f"{e}: validation posture {side} {row} is held again"), stacklevel=2
        )
        return None


def certified_route(robot, side: str, q_goal: np.ndarray, limits) -> tuple:
    """(posture, duration) waypoints of the contact motion to ``q_goal`` the pool certified,
    the transfer posture last (empty when there is none: the hold then goes straight)."""
    from planecal import sim

    plan = sim.motion_planner(robot, sim.ContactConfig(), limits).plan(side, q_goal)
    if not isinstance(plan, sim.ContactMotion):
        return ()
    return tuple(zip(plan.waypoints, plan.durations_s))


def hold_validation_posture(
    robot,
    chain_model,
    pool,
    side: str,
    row: int,
    errors: GeometricErrors,
    seed: int,
    via: tuple = (),
    elastic=None,
    compliance=None,
) -> Hold:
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
        return Hold.from_json_dict({"ok": False, "reason": "unreachable", "detail": detail})
    if not m.ok:
        return Hold.from_json_dict({"ok": False, "reason": m.reason, "detail": m.detail})
    if err > TRACKING_LIMIT_RAD:
        return Hold.from_json_dict(
            {
                "ok": False,
                "reason": "tracking",
                "holds": holds,
                "detail": f"the chain's joints stay {1e3 * err:.2f} mrad from the plan",
            }
        )
    true_zrp = np.asarray(m.z_roll_pitch[side])
    if compliance is not None:
        chain_model.observe(m)  # predict at the held posture's own load
    predicted = chain_model.measure(m.q_chain[side][None], theta)[0]
    return Hold.from_json_dict(
        {
            "ok": True,
            "z_roll_pitch_error": to_display_units(true_zrp[None])[0].tolist(),
            "holds": holds,
            "tracking_error_mrad": 1e3 * err,
            "prediction_error": to_display_units((predicted - true_zrp)[None])[0].tolist(),
            "q_held": m.joint_encoders,
            "ankle_wrenches": None
            if m.ankle_wrenches is None
            else {s: np.asarray(w).tolist() for s, w in m.ankle_wrenches.items()},
        }
    )


def _stats(errs: np.ndarray, failed: int) -> ModelStats:
    if errs.size == 0:
        return ModelStats(0, failed)
    return ModelStats(
        int(len(errs)),
        failed,
        PlaneError(*np.mean(np.abs(errs), axis=0).tolist()),
        PlaneError(*np.sqrt(np.mean(errs**2, axis=0)).tolist()),
        PlaneError(*np.max(np.abs(errs), axis=0).tolist()),
    )


AXES_6D = ("x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg")


def pose6d_validation(
    model: PlaneContactModel, models: dict[str, GeometricErrors], n_per_chain: int, seed: int
) -> Pose6D:
    """RMS per foot-frame axis of the foot -> contact pose error of each model against the truth
    (nominal and calibrated, per chain)."""
    post = random_postures(model, n_per_chain, seed)
    truth = models["truth"]
    out: dict = {}
    for side, Q in post.items():
        cm = model.chains[side]
        T_true = [cm.foot_to_contact(q, truth.chain_theta(side)) for q in Q]
        out[side] = {}
        for label in ("nominal", "calibrated"):
            theta = models[label].chain_theta(side)
            rows = []
            for q, Tt in zip(Q, T_true):
                Tm = cm.foot_to_contact(q, theta)
                dp = 1e3 * (Tm[:3, 3] - Tt[:3, 3])
                dr = np.degrees(pin.log3(Tm[:3, :3] @ Tt[:3, :3].T))
                rows.append(np.r_[dp, dr])
            e = np.array(rows)
            out[side][label] = PoseErrors(
                dict(zip(AXES_6D, np.sqrt(np.mean(e**2, axis=0)).tolist())),
                float(np.mean(np.linalg.norm(e[:, :3], axis=1))),
                float(np.mean(np.linalg.norm(e[:, 3:], axis=1))),
            )
    return Pose6D(n_per_chain, out)


def unseen_rows(pool, played: dict[str, list[int]], seed: int) -> dict[str, list[int]]:
    """Every pool row of each chain that was not played, in a seeded random order."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
    return {
        side: rng.permutation(np.setdiff1d(pool.rows_of(side), rows)).tolist()
        for side, rows in played.items()
    }


def belief_models(
    truth: GeometricErrors, calibrated: GeometricErrors
) -> dict[str, GeometricErrors]:
    """The errors each validation model believes in."""
    return {"nominal": GeometricErrors.zero(), "calibrated": calibrated, "truth": truth}


def run(ctx: StageContext) -> ValidationResult:
    """The validation stage: touch validation of the three models, and 6D pose errors."""
    ident = ctx.result("identification")
    rows = unseen_rows(ctx.folder.pool, ctx.result("experiment").played(), ctx.seed)
    models = belief_models(ctx.result("truth").errors, ident.errors)
    players = ctx.players()
    n = ctx.scenario.validation.postures_per_chain
    tick = ctx.progress("validation", int(MAX_ATTEMPTS_FACTOR * n) * len(rows))  # at most
    touch = touch_validation(
        players,
        rows,
        models,
        ctx.work,
        ctx.seed,
        ctx.keys["validation"],
        wanted=n,
        progress=tick,
        compliance=belief_compliance(ctx.scenario, ctx.bench, ident),
    )
    pose6d = pose6d_validation(
        build_model(ctx.bench), models, ctx.scenario.validation.pose6d_postures, ctx.seed + 5
    )
    return ValidationResult(touch, pose6d)
