"""Play the selected postures on the true robot in MuJoCo, one contact at a time.

Each chain plays its selected candidates, then replaces each failed contact by the candidate that
adds the most information to the contacts that succeeded (or, as an option, by the next-ranked
one), until it has the wanted number of successful contacts. Each contact
starts from the standing robot with its own encoder-noise stream (seeded by the
campaign seed, the chain and the pool row), so a contact's numbers do not depend on the ones
played before it: an interrupted campaign resumed with ``--resume`` gives the same numbers as an
uninterrupted one. Every finished contact is written at once, atomically: its summary
(``contacts/<side>_<row>.json``) and its time series (``.npz``).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable

import numpy as np

from planecal.calib.design.pool import Pool
from planecal.campaign.workdir import WorkDir


def goal_of(robot, pool: Pool, row: int) -> np.ndarray:
    """The planning configuration of pool candidate ``row`` (base pose + joints by name)."""
    joints = dict(zip(pool.joint_names.tolist(), pool.q[row]))
    return robot.planning.configuration(joints, pool.base_pose[row])


def contact_seed(seed: int, side: str, row: int) -> np.random.SeedSequence:
    return np.random.SeedSequence([seed, 0 if side == "left" else 1, row, 7])


Chooser = Callable[[list[int], list[int]], "int | None"]
"""chooser(succeeded rows, tried rows) -> the next pool row to play (None: none left)."""


def next_ranked(ranked: list[int]) -> Chooser:
    """The replacement an experimenter with a ranking would take: the next untried one."""
    def choose(succeeded: list[int], tried: list[int]) -> int | None:
        seen = set(tried)
        return next((int(r) for r in ranked if int(r) not in seen), None)
    return choose


def largest_gain(info, pool_idx: np.ndarray) -> Chooser:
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


def play_planned(robot, pool: Pool, planned: dict[str, list[int]], wanted: dict[str, int],
                 choosers: dict[str, Chooser], work: WorkDir, seed: int, key: str,
                 max_attempts_factor: float = 3.0, contact_options=None,
                 progress: Callable[[str], None] | None = None) -> list[dict]:
    """Play each chain's planned candidates, then replacements, until ``wanted[side]``
    contacts succeed.

    The planned ones are played first, in their order (a batch: with contacts in parallel they
    could all run at once); each failure (unreachable approach, torque or joint limit,
    collision...) is then made up by the candidate ``choosers[side]`` picks from what has
    succeeded so far, one at a time, up to ``max_attempts_factor`` times the wanted number of
    attempts. Returns every attempt's summary (reused when resumed).
    """
    from planecal import sim

    out = []
    for side, rows in planned.items():
        queue, tried, succeeded = [int(r) for r in rows], [], []
        while len(succeeded) < wanted[side] and len(tried) < max_attempts_factor * wanted[side]:
            replacing = not queue
            row = queue.pop(0) if queue else choosers[side](succeeded, tried)
            if row is None:
                break
            rec = stored(work, f"contacts/{side}_{row:05d}.json", key)
            if rec is None:
                stand_seeded(robot, contact_seed(seed, side, row))
                t0 = time.perf_counter()
                res = sim.play_contact(robot, side, goal_of(robot, pool, row), contact_options)
                rec = {"key": key, "side": side, "row": int(row), "rank": len(tried),
                       "replacement": replacing, "wall_s": time.perf_counter() - t0,
                       **res.to_json_dict()}
                work.write_npz(f"contacts/{side}_{row:05d}.npz", res.series.as_arrays())
                work.write_json(f"contacts/{side}_{row:05d}.json", rec)
            out.append(rec)
            tried.append(row)
            if rec["success"]:
                succeeded.append(row)
            if progress:
                progress(f"{side} #{len(tried) - 1} {rec['reason']}")
    return out


def stored(work: WorkDir, rel: str, key: str) -> dict | None:
    """The record at ``rel`` if it exists and was made with inputs of fingerprint ``key``."""
    if (work.root / rel).is_file():
        rec = work.read_json(rel)
        if rec.get("key") == key:
            return rec
    return None


def stand_seeded(robot, seed: np.random.SeedSequence) -> None:
    """Stand the robot with a fresh encoder-noise stream: seeded first, since standing reads
    the (noisy) encoders to close the legs, so what follows does not depend on what came
    before."""
    robot.scene.rng = np.random.default_rng(seed)
    robot.scene.ft_rng = np.random.default_rng(  # the ankle F/T noise: a stream of its own
        np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, 0xF7)))
    robot.stand()


def summarise(contacts: list[dict]) -> dict:
    """``attempted``, ``succeeded``, ``failures`` by reason, and what the truth says of them."""
    ok = [c for c in contacts if c["success"]]
    truth = [c["truth"] for c in ok if c.get("truth")]
    false3 = sum(1 for t in truth if not t["three_point"])
    true3 = [t for t in truth if t["three_point"]]
    return {
        "attempted": len(contacts), "succeeded": len(ok),
        "failures": dict(Counter(c["reason"] for c in contacts if not c["success"])),
        "per_chain": {s: {"attempted": sum(c["side"] == s for c in contacts),
                          "succeeded": sum(c["side"] == s for c in ok)}
                      for s in dict.fromkeys(c["side"] for c in contacts)},
        "declared_three_point_but_not": false3,
        "true_z_mm_max_abs": max((abs(t["z_mm"]) for t in truth), default=None),
        "true_tilt_deg_max": max((t["tilt_deg"] for t in truth), default=None),
        "three_point_true_z_mm_max_abs": max((abs(t["z_mm"]) for t in true3), default=None),
        "three_point_true_tilt_deg_max": max((t["tilt_deg"] for t in true3), default=None),
        "peak_force_n_max": max((t["peak_force_n"] for t in truth), default=None),
        "wall_s_per_contact": float(np.mean([c["wall_s"] for c in contacts])) if contacts
        else None,
        "sim_s_per_contact": float(np.mean([c["sim_time_s"] for c in contacts])) if contacts
        else None,
    }
