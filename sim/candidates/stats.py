"""Statistics of a generation run: attempts, acceptances, rejections per reason, solve times."""

from __future__ import annotations

import os
import platform
from collections import Counter
from collections.abc import Iterable, Sequence

import casadi as ca
import numpy as np

from planecal.calib.design.pool import Pool
from planecal.models import TABLE_PLANE
from planecal.sim.candidates.attempt import ACCEPTED, REJECTIONS, Attempt
from planecal.sim.candidates.config import CandidatesConfig
from planecal.sim.candidates.store import AttemptStore

PERCENTILES = (10, 50, 90, 99)


def distribution(values: Iterable[float]) -> dict:
    """count, mean, min, p10/p50/p90/p99 and max of some values (empty -> count 0)."""
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return {"count": 0}
    out = {"count": int(v.size), "mean": float(v.mean()), "min": float(v.min())}
    out.update({f"p{p}": float(np.percentile(v, p)) for p in PERCENTILES})
    out["max"] = float(v.max())
    return out


def outcome_counts(attempts: Sequence[Attempt]) -> dict:
    """attempts, accepted and rejected per reason (every reason listed, zeros included)."""
    c = Counter(a.outcome for a in attempts)
    return {
        "attempts": len(attempts),
        "accepted": c[ACCEPTED],
        "rejected": {r: c[r] for r in REJECTIONS},
    }


def machine() -> dict:
    """The machine a pool was generated on (timings depend on it): platform, CPUs, load."""
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or "unknown",
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "python": platform.python_version(),
        "casadi": ca.__version__,  # type: ignore[attr-defined]  # not in casadi's .pyi
    }


def _per_plane(states, store: AttemptStore, pool: Pool) -> dict:
    """``{"per_plane": {plane: {chain: counts}}}`` on a bench of several planes (else nothing:
    a table-only pool's statistics as before): targets, reachable ones, attempts, accepted
    and kept candidates of each chain on each plane."""
    if pool.target_plane is None:
        return {}
    rows = pool.row_planes()
    out: dict = {}
    for s in states:
        d = out.setdefault(s.plane, {}).setdefault(
            s.chain, {"targets": 0, "reachable": 0, "attempts": 0, "accepted": 0, "in_pool": 0}
        )
        mine = store.of_target(s.chain, s.index, s.done)
        d["targets"] += 1
        d["reachable"] += int(s.status != "unreachable")
        d["attempts"] += len(mine)
        d["accepted"] += sum(a.accepted for a in mine)
    for plane, chains in out.items():
        for side, d in chains.items():
            d["in_pool"] = int(np.sum((rows == plane) & (pool.chain == side)))
    return {"per_plane": out}


def generation_stats(
    config: CandidatesConfig,
    states,
    store: AttemptStore,
    pool: Pool,
    seconds: float,
    workers: int,
    resumed: int,
) -> dict:
    """The JSON-ready statistics written next to a pool.

    ``attempts`` counts every attempt run for the pool's targets, ``attempts = accepted + sum of
    rejected``. A round may run a few more attempts than a target needs: their acceptances count
    in ``accepted`` but are not kept; ``in_pool`` is what the pool holds.
    """
    used = [a for s in states for a in store.of_target(s.chain, s.index, s.done)]
    totals = outcome_counts(used)
    per_chain = {}
    for side in config.chains:
        mine = [a for a in used if a.chain == side]
        per_chain[side] = {
            "requested": config.per_chain,
            "in_pool": int(np.sum(pool.chain == side)),
            **outcome_counts(mine),
        }
    targets = []
    for s in states:
        mine = store.of_target(s.chain, s.index, s.done)
        targets.append(
            {
                "chain": s.chain,
                "index": s.index,
                "xy_m": [float(v) for v in s.xy_m],
                "quota": s.quota,
                "in_pool": min(s.accepted, s.quota),
                "status": s.status,
                **({} if s.plane == TABLE_PLANE else {"plane": s.plane}),
                **outcome_counts(mine),
            }
        )
    return {
        "requested": config.per_chain * len(config.chains),
        "in_pool": len(pool),
        "attempts": totals["attempts"],
        "accepted": totals["accepted"],
        "rejected": totals["rejected"],
        "acceptance_rate": totals["accepted"] / max(1, totals["attempts"]),
        "seconds": seconds,
        "attempt_cpu_s": sum(a.cpu_s for a in used),
        "attempt_cpu_time_s": distribution(a.cpu_s for a in used),
        "workers": workers,
        "resumed_attempts": resumed,
        "solve_time_s": {
            "all": distribution(a.solve_s for a in used),
            "accepted": distribution(a.solve_s for a in used if a.accepted),
        },
        "check_time_s": distribution(a.check_s for a in used if a.check_s > 0),
        "iterations": {
            "all": distribution(a.iterations for a in used),
            "accepted": distribution(a.iterations for a in used if a.accepted),
        },
        "per_chain": per_chain,
        "targets": targets,
        "unreachable_targets": [
            {"chain": t["chain"], "index": t["index"]}
            for t in targets
            if t["status"] == "unreachable"
        ],
        **_per_plane(states, store, pool),
        "config": config.to_json_dict(),
        "machine": machine(),
    }
