"""The experiment stage: play the selected postures on the true robot in MuJoCo, in batches
of parallel contacts.

Each chain plays its selected candidates (one batch, both chains at once), then replaces the
failed contacts by the candidates that add the most information to the contacts that succeeded
(or, as an option, by the next-ranked ones), a batch of as many as are missing at a time, until
it has the wanted number of successful contacts. Each contact starts from the standing robot
with its own encoder-noise stream (seeded by the campaign seed, the chain and the pool row), so
a contact's numbers do not depend on the ones played before it nor on the process that played
it: the results are the same for any number of workers, and an interrupted campaign resumed
with ``--resume`` gives the same numbers as an uninterrupted one. Every contact is written
atomically as soon as it and those before it in its batch are done (so in a fixed order): its
summary (``contacts/<side>_<row>.json``) and its time series (``.npz``).
"""

from __future__ import annotations

import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from typing import cast

import numpy as np

from planecal.calib.design.pool import Pool
from planecal.campaign.folder import CampaignFolder
from planecal.campaign.integrity import CorruptRecord, CorruptWarning
from planecal.campaign.results import (
    ContactAttempt,
    ContactRecord,
    ExperimentResult,
    SelectionResult,
)
from planecal.campaign.stages.context import StageContext
from planecal.campaign.workdir import WorkDir


def goal_of(robot, pool: Pool, row: int) -> np.ndarray:
    """The planning configuration of pool candidate ``row`` (base pose + joints by name)."""
    joints = dict(zip(pool.joint_names.tolist(), pool.q[row]))
    return robot.planning.configuration(joints, pool.base_pose[row])


def contact_seed(seed: int, side: str, row: int) -> np.random.SeedSequence:
    """The noise stream of contact ``side`` ``row``: the same whichever worker plays it."""
    return np.random.SeedSequence([seed, 0 if side == "left" else 1, row, 7])


Chooser = Callable[[list[int], list[int]], "int | None"]
"""chooser(succeeded rows, tried rows) -> the next pool row to play (None: none left)."""


def next_ranked(ranked: list[int]) -> Chooser:
    """The replacement an experimenter with a ranking would take: the next untried one."""

    def choose(succeeded: list[int], tried: list[int]) -> int | None:
        seen = set(tried)
        return next((int(r) for r in ranked if int(r) not in seen), None)

    return choose


def largest_gain_chooser(info, pool_idx: np.ndarray) -> Chooser:
    """The replacement that adds the most to the design already played: the untried candidate
    of largest log det gain over the information of the successful contacts
    (`planecal.calib.design.exchange.largest_gain`); ``info`` is the chain's candidate
    information, ``pool_idx`` its row -> pool row."""
    from planecal.calib.design.exchange import largest_gain as best

    local = {int(r): i for i, r in enumerate(pool_idx)}

    def choose(succeeded: list[int], tried: list[int]) -> int | None:
        free = np.setdiff1d(np.arange(len(pool_idx)), [local[int(r)] for r in tried])
        if free.size == 0:
            return None
        return int(pool_idx[best(info, [local[int(r)] for r in succeeded], free)])

    return choose


def play_one(
    robot, pool: Pool, side: str, row: int, seed: int, contact_options=None, motion_limits=None
) -> tuple[ContactRecord, dict]:
    """Play pool candidate ``row`` from the standing robot with the contact's own noise stream:
    its record and its time-series arrays (what one worker does per contact). The motion
    played is the one the pool certified (``motion_limits``: the pool's,
    `CandidatesConfig.motion_limits`)."""
    from planecal import sim

    stand_seeded(robot, contact_seed(seed, side, row))
    plane = str(pool.row_planes()[row])  # "table" throughout a table-only pool
    res = sim.play_contact(
        robot, side, goal_of(robot, pool, row), contact_options, motion_limits, plane
    )
    record = ContactRecord.from_json_dict({"side": side, "row": int(row), **res.to_json_dict()})
    return record, res.series.as_arrays()


def play_planned(
    players,
    planned: dict[str, list[int]],
    wanted: dict[str, int],
    choosers: dict[str, Chooser],
    work: WorkDir,
    seed: int,
    key: str,
    max_attempts_factor: float = 3.0,
    progress: Callable[[str], None] | None = None,
) -> list[ContactRecord]:
    """Play each chain's planned candidates, then replacements, until ``wanted[side]``
    contacts succeed.

    Contacts are played in batches, every chain's at once, on ``players``
    (`planecal.campaign.workers.Players`): first the planned candidates; then, while a chain
    has fewer successes than wanted and has tried fewer than ``max_attempts_factor`` times the
    wanted number, a batch of as many replacements as it misses, which ``choosers[side]``
    picks one after another as if each of them succeeded. What is played depends on the
    results of earlier batches only, never on the number of workers nor on the order in which
    contacts finish. Each contact is written as soon as those before it in its batch are (records
    are reused by ``key`` when resumed). Returns every attempt's record, chain by chain in the
    order tried.
    """
    sides = list(planned)
    cap = {s: int(max_attempts_factor * wanted[s]) for s in sides}
    tried: dict[str, list[int]] = {s: [] for s in sides}
    succeeded: dict[str, list[int]] = {s: [] for s in sides}
    records: dict[str, list[ContactRecord]] = {s: [] for s in sides}
    batch = {s: [int(r) for r in planned[s]][: cap[s]] if wanted[s] > 0 else [] for s in sides}
    n_batch = 0
    while any(batch.values()):
        jobs = [(s, row, len(tried[s]) + i) for s in sides for i, row in enumerate(batch[s])]
        for (side, row, rank), rec in zip(
            jobs, _play_batch(players, jobs, n_batch, work, seed, key)
        ):
            records[side].append(rec)
            tried[side].append(row)
            if rec.success:
                succeeded[side].append(row)
            if progress:
                progress(f"{side} #{rank} {rec.reason}")
        n_batch += 1
        batch = {
            s: replacements(
                choosers[s],
                succeeded[s],
                tried[s],
                min(wanted[s] - len(succeeded[s]), cap[s] - len(tried[s])),
            )
            for s in sides
        }
    return [rec for s in sides for rec in records[s]]


def replacements(choose: Chooser, succeeded: list[int], tried: list[int], n: int) -> list[int]:
    """Up to ``n`` rows for the next batch, each picked by ``choose`` as if the ones picked
    before it had succeeded (a replacement batch cannot wait for its own results)."""
    out: list[int] = []
    while len(out) < n:
        row = choose(succeeded + out, tried + out)
        if row is None:
            break
        out.append(int(row))
    return out


def _play_batch(
    players, jobs: list[tuple[str, int, int]], n_batch: int, work: WorkDir, seed: int, key: str
) -> Iterator[ContactRecord]:
    """The records of ``jobs`` (side, row, rank) in their order: stored ones reused, the others
    played on ``players`` (all queued at once) and written in that order as they come."""
    folder = CampaignFolder(work.root)
    stored_recs = {(s, r): stored_contact(folder, s, r, key) for s, r, _ in jobs}
    todo = [(s, r) for s, r, _ in jobs if stored_recs[(s, r)] is None]
    played = players.run([("contact", s, r, seed) for s, r in todo])
    for side, row, rank in jobs:
        rec = stored_recs[(side, row)]
        if rec is None:
            out = next(played)
            rec = out["record"].played(key, rank, n_batch, out["wall_s"], out["worker_pid"])
            series = f"contacts/{rec.stem}.npz"
            work.write_npz(series, out["arrays"])
            work.write_record(f"contacts/{rec.stem}.json", rec.to_json_dict(), [series])
        yield rec


def stored_contact(folder: CampaignFolder, side: str, row: int, key: str) -> ContactRecord | None:
    """The contact already played from inputs ``key``, its record and series sound; None:
    to be played (a corrupt one with a `CorruptWarning` naming the file)."""
    try:
        return folder.contact(side, row, key, series=True)
    except CorruptRecord as e:
        warnings.warn(CorruptWarning(f"{e}: contact {side} {row} is played again"), stacklevel=2)
        return None


def stand_seeded(robot, seed: np.random.SeedSequence) -> None:
    """Stand the robot with a fresh encoder-noise stream: seeded first, since standing reads
    the (noisy) encoders to close the legs, so what follows does not depend on what came
    before."""
    robot.scene.rng = np.random.default_rng(seed)
    robot.scene.ft_rng = np.random.default_rng(  # the ankle F/T noise: a stream of its own
        np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, 0xF7))
    )
    robot.stand()


def summarise(contacts: list[ContactRecord]) -> dict:
    """``attempted``, ``succeeded``, ``failures`` by reason, and what the truth says of them.

    ``not_played`` counts the attempts whose motion was not certified (``motion_*``: nothing
    moved; none when the pool was certified with the same limits), ``played_failures`` the
    failures of certified motions by reason: what the certificate cannot see (the true
    geometry, compliance, contact dynamics, noise)."""
    ok = [c for c in contacts if c.success]
    truth = [c.truth for c in ok if c.truth]
    false3 = sum(1 for t in truth if not t["three_point"])
    true3 = [t for t in truth if t["three_point"]]
    failed = [c for c in contacts if not c.success]
    played = [c for c in failed if not c.reason.startswith("motion_")]
    return {
        "attempted": len(contacts),
        "succeeded": len(ok),
        "failures": dict(Counter(c.reason for c in failed)),
        "not_played": len(failed) - len(played),
        "played_failures": dict(Counter(c.reason for c in played)),
        "true_three_point": len(true3),
        "per_chain": {
            s: {
                "attempted": sum(c.side == s for c in contacts),
                "succeeded": sum(c.side == s for c in ok),
            }
            for s in dict.fromkeys(c.side for c in contacts)
        },
        "declared_three_point_but_not": false3,
        "true_z_mm_max_abs": max((abs(t["z_mm"]) for t in truth), default=None),
        "true_tilt_deg_max": max((t["tilt_deg"] for t in truth), default=None),
        "three_point_true_z_mm_max_abs": max((abs(t["z_mm"]) for t in true3), default=None),
        "three_point_true_tilt_deg_max": max((t["tilt_deg"] for t in true3), default=None),
        "peak_force_n_max": max((t["peak_force_n"] for t in truth), default=None),
        # (a played contact has its wall and simulated times)
        "wall_s_per_contact": (
            float(np.mean(cast(list[float], [c.wall_s for c in contacts]))) if contacts else None
        ),
        "sim_s_per_contact": (
            float(np.mean(cast(list[float], [c.sim_time_s for c in contacts])))
            if contacts
            else None
        ),
    }


def choosers(ctx: StageContext, selection: SelectionResult) -> dict[str, Chooser]:
    """How each chain replaces a failed contact (``[selection] replacement``)."""
    if ctx.scenario.selection.replacement == "next_ranked":
        return {s: next_ranked(c.ranked_rows) for s, c in selection.chains.items()}
    from planecal.calib.design.selection import model_information

    out = {}
    for s in selection.chains:
        rows, info = model_information(
            ctx.folder.pool_postures, s, ctx.scenario.selection.weighting
        )
        out[s] = largest_gain_chooser(info, rows)
    return out


def run(ctx: StageContext) -> ExperimentResult:
    """The experiment stage: play each chain's selected rows in MuJoCo, replacing failures."""
    selection = ctx.result("selection")
    planned = {s: c.pool_rows for s, c in selection.chains.items()}
    wanted = {s: c.k for s, c in selection.chains.items()}
    players = ctx.players()
    tick = ctx.progress("contacts", sum(wanted.values()))
    contacts = play_planned(
        players,
        planned,
        wanted,
        choosers(ctx, selection),
        ctx.work,
        ctx.seed,
        ctx.keys["contact"],
        progress=tick,
    )
    return ExperimentResult(summarise(contacts), [ContactAttempt.of(c) for c in contacts])
