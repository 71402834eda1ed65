"""Generate a candidate pool: attempts scheduled per target, run on all cores.

Every target of a chain has a quota (``per_chain`` split over its targets). Attempts of a target
run in rounds: a probe round (``probe_attempts``; all failed -> the target is unreachable), then
rounds sized from the acceptance rate seen so far, until the quota is met or the target's attempt
budget is spent. A target keeps the first ``quota`` accepted attempts in index order. Round sizes
depend only on earlier results, and each attempt only on its own seed, so the pool does not depend
on the number of workers. Only an attempt stopped by the per-solve CPU-time budget can differ
between machines (it is reported as ``ik_time_budget``; none on the 2-core dev machine, loaded
or not: a wall-time budget lost 40 % of the attempts of a pool built beside other work).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from tqdm import tqdm

from planecal.calib.design.pool import PLANE_DTYPE, Pool
from planecal.models import TABLE_PLANE, Bench, load_pinocchio_model
from planecal.sim.candidates.attempt import AttemptConfig, CandidateSampler
from planecal.sim.candidates.config import CandidatesConfig
from planecal.sim.candidates.stats import generation_stats
from planecal.sim.candidates.store import AttemptStore

TASK_ATTEMPTS = 4
"""Attempts per task sent to a worker (small: keeps all cores busy to the end of a round)."""
CHECKPOINT_EVERY_S = 10.0
PRIOR_ACCEPTANCE = 0.3
"""Acceptance rate assumed for a target's first round (measured: 0.2-0.6 on the paper table)."""
ROUND_AIM = 0.9
"""A round runs this fraction of the attempts its target's quota is expected to need: a short
round costs one more round (a few ms of idle workers), an overlong one wasted attempts."""


@dataclass
class TargetState:
    """Progress of one target (on the table or on a further plane of the bench)."""

    chain: str
    index: int
    xy_m: np.ndarray
    quota: int
    max_attempts: int
    done: int = 0
    accepted: int = 0
    status: str = "open"
    plane: str = TABLE_PLANE
    """The plane the target lies on (``xy_m`` is in its frame)."""

    def plan(self, probe: int) -> int:
        """How many more attempts this round: the first round at most the probe; while none
        succeeded, up to the probe only; then ``ROUND_AIM`` x the attempts the acceptance rate
        seen so far says the rest of the quota needs, at most as many as done so far.

        Aiming short and growing at most 2x per round keeps the surplus small: a noisy rate
        from a 24-attempt probe (4 in 24 on a target that accepts 1 in 3) once made a round of
        548 attempts, and the surplus was 25 % of the paper pool's attempts (measured; a
        simulation of these rules on the measured per-target rates: 1.9 % over the attempts
        that the quotas need, in ~7 rounds).
        """
        need = self.quota - self.accepted
        if not self.accepted:
            n = math.ceil(1.15 * need / PRIOR_ACCEPTANCE) + 2
            n = min(n, probe) if self.done == 0 else max(0, probe - self.done)
        else:
            n = math.ceil(ROUND_AIM * need * self.done / self.accepted) + 1
            n = min(n, max(probe, self.done))
        return max(0, min(n, self.max_attempts - self.done))

    def update(self, store: AttemptStore, probe: int) -> None:
        """Count the accepted attempts of the ``done`` first and close the target when its quota
        is met, none of the ``probe`` first succeeded or it used its ``max_attempts``."""
        self.accepted = sum(a.accepted for a in store.of_target(self.chain, self.index, self.done))
        if self.accepted >= self.quota:
            self.status = "complete"
        elif self.accepted == 0 and self.done >= probe:
            self.status = "unreachable"
        elif self.done >= self.max_attempts:
            self.status = "exhausted"


_SAMPLER: CandidateSampler | None = None


def _init_worker(bench: Bench, settings: AttemptConfig) -> None:
    global _SAMPLER
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _SAMPLER = CandidateSampler(bench, settings)


def _run_task(task) -> list:
    sampler = _SAMPLER
    if sampler is None:
        raise RuntimeError("no CandidateSampler in this process: _init_worker has not run")
    chain, target, xy, indices, seed, plane = task
    return [sampler.attempt(chain, target, xy, i, seed, plane) for i in indices]


class _Runner:
    """Runs tasks in this process (one worker) or on a process pool built once."""

    def __init__(self, bench: Bench, settings: AttemptConfig, workers: int):
        self.workers = workers
        if workers == 1:
            _init_worker(bench, settings)
            self._pool = None
        else:
            # fork: workers start in ms and need no importable __main__ (scripts, notebooks);
            # the parent holds no solver threads at this point
            method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
            ctx = mp.get_context(method)
            self._pool = ctx.Pool(workers, initializer=_init_worker, initargs=(bench, settings))

    def run(self, tasks: list) -> Iterator[list]:
        if self._pool is None:
            return map(_run_task, tasks)
        return self._pool.imap_unordered(_run_task, tasks)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()


def generate_pool(
    config: CandidatesConfig,
    bench: Bench | None = None,
    workers: int | None = None,
    progress: bool = True,
    checkpoint: str | Path | None = None,
    on_round: Callable[[list[TargetState]], None] | None = None,
) -> tuple[Pool, dict]:
    """Run the attempts a pool needs and assemble it.

    Args:
        config: sizes, targets, margins, solver limits and seed.
        bench: feet, table and gripper (default: the default bench).
        workers: processes (default: all cores).
        progress: show a tqdm bar (stderr) with rate and ETA.
        checkpoint: npz path where attempts are saved as they come (every few seconds, and when
            the run stops, interrupted or not), and resumed from; it must come from a run of
            the same config and bench (`build_pool` keeps it under the pool's cache key).
        on_round: called with the target states after each round (tests, logging).

    Returns:
        The pool and its statistics (a JSON-ready dict).
    """
    bench = bench or Bench()
    workers = max(1, workers or os.cpu_count() or 1)
    t0 = time.perf_counter()
    store = (
        AttemptStore.load(checkpoint)
        if checkpoint and Path(checkpoint).is_file()
        else AttemptStore()
    )
    resumed = len(store)
    states = []
    for side in config.chains:
        targets = config.targets(side, bench)
        states += [
            TargetState(side, t, xy, quota, config.max_attempts(quota), plane=plane)
            for t, ((plane, xy), quota) in enumerate(zip(targets, config.quotas(len(targets))))
        ]
    bar = tqdm(
        total=sum(s.quota for s in states),
        unit="cand",
        desc="candidates",
        disable=not progress,
        dynamic_ncols=True,
        smoothing=0.05,
    )
    runner = _Runner(bench, config.attempt_settings(), workers)
    last_save = time.perf_counter()
    try:
        while any(s.status == "open" for s in states):
            open_states = [s for s in states if s.status == "open"]
            tasks = []
            for s in open_states:
                n = s.plan(config.probe_attempts)
                todo = [i for i in range(s.done, s.done + n) if (s.chain, s.index, i) not in store]
                tasks += [
                    (s.chain, s.index, s.xy_m, todo[k : k + TASK_ATTEMPTS], config.seed, s.plane)
                    for k in range(0, len(todo), TASK_ATTEMPTS)
                ]
                s.done += n
            counted = {(s.chain, s.index): s.accepted for s in states}
            for result in runner.run(tasks):
                store.add(result)
                for a in result:
                    counted[(a.chain, a.target)] += a.accepted
                bar.n = sum(min(counted[(s.chain, s.index)], s.quota) for s in states)
                bar.set_postfix(attempts=len(store), refresh=False)
                bar.update(0)
                if checkpoint and time.perf_counter() - last_save > CHECKPOINT_EVERY_S:
                    store.save(checkpoint)
                    last_save = time.perf_counter()
            for s in open_states:
                s.update(store, config.probe_attempts)
            bar.n = sum(min(s.accepted, s.quota) for s in states)
            bar.refresh()
            if checkpoint:
                store.save(checkpoint)
            if on_round:
                on_round(states)
    finally:
        runner.close()
        bar.close()
        if checkpoint and len(store) > resumed:
            store.save(checkpoint)
    seconds = time.perf_counter() - t0
    pool = assemble_pool(config, bench, states, store)
    stats = generation_stats(config, states, store, pool, seconds, workers, resumed)
    return pool, stats


def assemble_pool(
    config: CandidatesConfig, bench: Bench, states: list[TargetState], store: AttemptStore
) -> Pool:
    """The first ``quota`` accepted attempts of every target, chain by chain, target by target
    (``target_plane`` only on a bench of several planes: a table-only pool file is as before)."""
    chosen, targets, target_chain, target_plane = [], [], [], []
    for g, s in enumerate(states):
        targets.append(s.xy_m)
        target_chain.append(s.chain)
        target_plane.append(s.plane)
        ok = [a for a in store.of_target(s.chain, s.index, s.done) if a.accepted]
        chosen += [(g, a) for a in ok[: s.quota]]
    names = np.array(list(load_pinocchio_model().names)[1:], dtype=str)
    offsets = {
        side: pin.SE3ToXYZQUAT(pin.SE3(bench.contact_in_tool(side))) for side in config.chains
    }
    P = bench.table.plane_in_world()
    n = len(chosen)

    def col(f, shape=()):
        return np.array([f(g, a) for g, a in chosen], dtype=float).reshape(n, *shape)

    return Pool(
        joint_names=names,
        q=col(lambda g, a: a.q, (len(names),)),
        base_pose=col(lambda g, a: a.base_pose, (7,)),
        chain=np.array([a.chain for _, a in chosen], dtype="U8").reshape(n),
        target=np.array([g for g, _ in chosen], dtype=np.int64).reshape(n),
        targets=np.array(targets, dtype=float).reshape(len(states), 2),
        target_chain=np.array(target_chain, dtype="U8"),
        contact_offset=col(lambda g, a: offsets[a.chain], (7,)),
        plane=np.r_[P[2, 3], P[:3, 2]],
        ik_residual=col(lambda g, a: a.ik_residual),
        com_margin_m=col(lambda g, a: a.com_margin_m),
        clearance_m=col(lambda g, a: a.clearance_m),
        yaw_rad=col(lambda g, a: a.yaw_rad),
        attempt=np.array([a.index for _, a in chosen], dtype=np.int64).reshape(n),
        target_plane=np.array(target_plane, dtype=PLANE_DTYPE) if bench.planes else None,
    )
