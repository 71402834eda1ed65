"""Contacts and validation holds of one campaign on N processes, each with its own robot.

Every job (one contact, or one validation hold with one model) starts by standing the robot
with its own seeded encoder-noise stream (`planecal.campaign.stages.experiment.stand_seeded`),
so its result depends only on its inputs, never on which process played it nor on what that
process played before: a campaign's numbers are the same for any number of workers. Results
come back in the order the jobs were given, not in the order they finish.

With one worker the jobs run in this process (no start-up cost: what a study's Ray task does).
With more, the worker processes are started once per campaign with 'spawn' (MuJoCo and
pinocchio objects cannot be pickled, and forking a parent whose solver and BLAS threads already
ran is unsafe); each builds its robot once from the truth and the scenario, and runs one BLAS
thread so that N workers use N cores. Jobs send pool rows and seeds; results come back as JSON
records and time-series arrays.
"""

from __future__ import annotations

import hashlib
import os
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from typing import TYPE_CHECKING, Any

import numpy as np

from planecal.calib import GeometricErrors
from planecal.calib.design.pool import Pool
from planecal.config import ExperimentConfig

if TYPE_CHECKING:
    from planecal.calib.model.plane_contact import PlaneContactModel
    from planecal.campaign.results.validation import Hold
from planecal.core.errors import PlanecalError
from planecal.models import Bench


def default_workers() -> int:
    """The machine's cores (what ``--workers`` defaults to)."""
    return os.cpu_count() or 1


def check_workers(workers: int | None) -> int:
    """``workers`` (None: `default_workers`), or a one-line error when it is below 1."""
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise PlanecalError(f"workers must be an integer >= 1, got {workers!r}")
    return int(workers)


def encoder_cyclic_phases(truth: GeometricErrors, n: int = 32) -> tuple[float, ...]:
    """The ``n`` encoders' cyclic-error phases [rad], uniform in [0, 2 pi), drawn from a
    stream seeded by the truth's values: one draw per truth (so per seed), the same in every
    process that builds that robot."""
    digest = hashlib.sha256(repr(sorted(truth.values.items())).encode()).digest()
    rng = np.random.default_rng(np.random.SeedSequence(int.from_bytes(digest[:16], "little")))
    return tuple(float(v) for v in rng.uniform(0.0, 2 * np.pi, n))


def build_robot(experiment: ExperimentConfig, bench: Bench, truth: GeometricErrors):
    """The controller on the true scene: the error-injected robot with the scenario's encoders,
    ankle F/T sensors, hip-flex compliance and series-elastic joints (each only when > 0, so
    that a rigid scenario builds the rigid scene bit for bit)."""
    from planecal import sim

    e = experiment
    enc = sim.EncoderConfig(
        sigma_rad=float(np.deg2rad(e.encoder_sigma_deg)),
        resolution_rad=float(np.deg2rad(e.encoder_resolution_deg)),
        cyclic_amplitude_rad=float(np.deg2rad(e.encoder_cyclic_deg)),
        cyclic_phase_rad=encoder_cyclic_phases(truth) if e.encoder_cyclic_deg > 0 else (),
    )
    extra: dict[str, Any] = {
        k: getattr(e, k)
        for k in (
            "hip_flex_stiffness_nm_per_rad",
            "leg_compliance_nm_per_rad",
            "torso_compliance_nm_per_rad",
            "arm_compliance_nm_per_rad",
        )
        if getattr(e, k) > 0
    }
    ft = sim.ForceTorqueConfig(
        force_sigma_n=e.ankle_ft_force_sigma_n, torque_sigma_nm=e.ankle_ft_torque_sigma_nm
    )
    scene = sim.build_scene(truth, bench, sim.SceneConfig(encoders=enc, ankle_ft=ft, **extra))
    return sim.SimRobot(scene)


@dataclass(frozen=True)
class PlayerConfig:
    """What a worker needs to build its robot and play pool rows (all picklable)."""

    truth: dict[str, float]
    """The injected errors' values (`GeometricErrors.values`, as a plain dict)."""
    bench: Bench
    experiment: ExperimentConfig
    pool: Pool
    contact_options: object = None
    """`planecal.sim.ContactConfig` of the contacts (None: the defaults)."""
    motion_limits: object = None
    """`planecal.sim.MotionLimitsConfig` the pool certified its motions with (None: the
    defaults)."""

    @classmethod
    def of(
        cls,
        truth: GeometricErrors,
        bench: Bench,
        experiment: ExperimentConfig,
        pool: Pool,
        contact_options=None,
        motion_limits=None,
    ) -> PlayerConfig:
        """The config of a campaign's players (the truth's values as a plain dict)."""
        return cls(dict(truth.values), bench, experiment, pool, contact_options, motion_limits)


class _Player:
    """One process's robot (built once), and the jobs it knows how to play."""

    def __init__(self, spec: PlayerConfig):
        self.spec = spec
        self.robot = build_robot(spec.experiment, spec.bench, GeometricErrors(spec.truth))
        self.chains: PlaneContactModel | None = None
        self.elastic: Any = None  # the elastic model, built at the first hold that needs it
        self._routes: dict[tuple[str, int], tuple] = {}

    def contact(self, side: str, row: int, seed: int) -> dict:
        """One contact of the experiment: its record and its time-series arrays."""
        from planecal.campaign.stages.experiment import play_one

        t0 = time.perf_counter()
        record, arrays = play_one(
            self.robot,
            self.spec.pool,
            side,
            row,
            seed,
            self.spec.contact_options,
            self.spec.motion_limits,
        )
        return {
            "record": record,
            "arrays": arrays,
            "wall_s": time.perf_counter() - t0,
            "worker_pid": os.getpid(),
        }

    def hold(
        self,
        side: str,
        row: int,
        label: str,
        errors: dict[str, float],
        seed: int,
        compliance: dict[str, float] | None = None,
    ) -> Hold:
        """One validation posture planned with one model's chain (elastic with
        ``compliance``) and held (`hold_validation_posture`)."""
        from planecal.calib import build_model
        from planecal.calib.model.elastic import build_elastic_model
        from planecal.campaign.stages.experiment import goal_of
        from planecal.campaign.stages.validation import certified_route, hold_validation_posture

        if self.chains is None:
            self.chains = build_model(self.robot.scene.bench)
        if compliance is not None and self.elastic is None:
            self.elastic = build_elastic_model(self.robot.scene.bench)
        if (side, row) not in self._routes:  # planned once for the three models' holds
            self._routes[(side, row)] = certified_route(
                self.robot, side, goal_of(self.robot, self.spec.pool, row), self.spec.motion_limits
            )
        return hold_validation_posture(
            self.robot,
            self.chains.chains[side],
            self.spec.pool,
            side,
            row,
            GeometricErrors(errors),
            seed,
            self._routes[(side, row)],
            self.elastic,
            compliance,
        )

    def holds(
        self,
        side: str,
        row: int,
        models: list[tuple[str, dict[str, float], dict[str, float] | None]],
        seed: int,
    ) -> list[Hold]:
        """`hold` of one row with each (label, errors, compliance) in turn: one job per row, so
        that its route is certified once whichever worker plays it (each hold stands the robot
        with the row's own noise stream: the same holds as one job per model)."""
        return [self.hold(side, row, label, errors, seed, c) for label, errors, c in models]

    def run(self, job: tuple):
        kind, *args = job
        return getattr(self, kind)(*args)


_WORKER: _Player | None = None
"""This worker process's player (set by `_start_worker`)."""


def _start_worker(player: type[_Player], spec: PlayerConfig) -> None:
    global _WORKER
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)  # for the life of the process: one core per worker
    _WORKER = player(spec)


def _run_in_worker(job: tuple):
    assert _WORKER is not None, "a worker process starts with _start_worker"
    return _WORKER.run(job)


class Players:
    """Plays jobs (``("contact", side, row, seed)``, ``("hold", side, row, label, errors,
    seed)`` or ``("holds", side, row, [(label, errors, compliance), ...], seed)``) on
    ``workers`` processes, or in this process with one; `close` ends them.

    Args:
        spec: what each player's robot is built from.
        workers: processes (1: in this process, started on first use).
    """

    player: type[_Player] = _Player
    """The player each process (or this one, with one worker) builds from the spec."""

    def __init__(self, spec: PlayerConfig, workers: int = 1):
        self.spec = spec
        self.workers = check_workers(workers)
        self._local: _Player | None = None
        self._executor: ProcessPoolExecutor | None = None
        self._futures: list[Future] = []

    def run(self, jobs: Iterable[tuple]) -> Iterator:
        """Each job's result, in the order of ``jobs``, as soon as it and those before it are
        done (all jobs are queued at once: the workers never wait for the caller)."""
        jobs = list(jobs)
        if not jobs:
            return iter(())
        if self.workers == 1:
            return self._run_here(jobs)
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                self.workers,
                mp_context=get_context("spawn"),
                initializer=_start_worker,
                initargs=(self.player, self.spec),
            )
        futures = [self._executor.submit(_run_in_worker, j) for j in jobs]
        self._futures = futures
        return _in_order(futures)

    def _run_here(self, jobs: list[tuple]) -> Iterator:
        from planecal.core.blas import single_blas_thread

        if self._local is None:
            self._local = self.player(self.spec)
        for job in jobs:
            with single_blas_thread():  # as in a worker process: same numbers for any N
                result = self._local.run(job)
            yield result

    def close(self) -> None:
        """End the worker processes: jobs not started yet are cancelled, and when a job is still
        running (the caller stopped on an error, Ctrl-C or SIGTERM) the workers are terminated
        rather than waited for (its result would be thrown away; a resumed run plays it)."""
        if self._executor is not None:
            if any(not f.done() for f in self._futures):
                for f in self._futures:
                    f.cancel()
                for process in list(getattr(self._executor, "_processes", {}).values()):
                    process.terminate()  # ProcessPoolExecutor has no public way before 3.14
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
        self._futures = []
        self._local = None

    def __enter__(self) -> Players:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _in_order(futures: list[Future]) -> Iterator:
    try:
        for f in futures:
            yield f.result()
    finally:  # the caller stopped early (an error): drop what has not started
        for f in futures:
            f.cancel()
