"""The study driver: every run as a Ray task, locally or on a cluster; results as they finish.

Without an address a fresh local Ray instance is started (``address="local"``: never one that
another ``ray start`` left running); with ``address`` (or ``RAY_ADDRESS``) the driver joins that
cluster, with the token that ``RAY_AUTH_TOKEN_PATH`` names when the cluster uses token
authentication (Ray 2.61's default). Each finished run is written to ``DIR/runs/<run_id>/``
(built in a temporary folder, then renamed into place; its run.json checks itself, see
`planecal.study.record`) and as a row into results.csv and results.json (rewritten atomically
after every run), so an interrupted study loses no finished run and ``resume=True`` runs only
the missing ones.

A run whose worker or node dies is rerun by the driver (up to `MAX_RETRIES` times, each attempt
listed in its run.json); a node that dies takes the heavy files of the runs that finished on it,
and their run.json says so (`planecal.study.nodes`).
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
import warnings
from pathlib import Path

from planecal.core.atomic import atomic_write_text
from planecal.core.errors import PlanecalError
from planecal.core.jsonio import input_hash
from planecal.study.nodes import POLL_S, NodeWatch, node_deaths
from planecal.study.record import StudyWarning, new_record, read_kept, write_run_folder
from planecal.study.rows import failed_row, row_from_report, write_results
from planecal.study.spec import RunConfig, Study

CPUS_PER_RUN = 1
"""CPUs each run's task reserves by default: a campaign plays its contacts in its own process
(``workers=1``) with one BLAS thread (the driver builds the candidate pool, the one stage that
uses every core, before dispatching), and a round trip is one process too. With
``workers_per_run`` N, a campaign reserves N CPUs and plays its contacts on N processes."""
MAX_RETRIES = 2
"""Reruns of a run whose worker died (killed, out of memory, node lost), by the driver, which
lists each lost attempt in the run's run.json; an exception in the run is not retried: it
becomes an error row. A run lost more often is a ``lost`` row (``--resume`` runs it again)."""
RAY_MISSING = (
    "planecal study needs Ray: pip install -e '.[cluster]' in the planecal checkout "
    "(or pip install 'ray>=2.61,<3')"
)


def import_ray():
    """The ray module, or a PlanecalError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise PlanecalError(RAY_MISSING) from None
    return ray


def run_study(
    study: Study,
    out: str | Path,
    address: str | None = None,
    resume: bool = False,
    max_parallel: int | None = None,
    collect: bool = False,
    progress: bool = True,
    num_cpus: int | None = None,
    ray_temp_dir: str | None = None,
    workers_per_run: int = CPUS_PER_RUN,
) -> list[dict]:
    """Run (or resume) ``study`` into ``out``; returns the rows, in the study's run order.

    Args:
        study: the loaded study file.
        out: the study's folder (runs/<run_id>/, results, report).
        address: a Ray cluster to join ("HOST:PORT"); None: ``RAY_ADDRESS`` if set, else a fresh
            local instance.
        max_parallel: at most this many runs in flight (default: as many as Ray's CPUs allow).
        resume: continue the study already in ``out``: its finished runs with the same
            inputs are kept, the others run.
        collect: also bring back each run's heavy files (recording, URDFs, arrays).
        progress: a progress bar on stderr (a line per run when stderr is not a terminal).
        num_cpus: CPUs of the local instance (default: all cores).
        ray_temp_dir: the local instance's temp folder (default: Ray's).
        workers_per_run: processes each campaign plays its contacts on, and the CPUs its task
            reserves (the numbers do not depend on it).
    """
    ray = import_ray()
    out = Path(out)
    runs = study.runs()
    _claim(out, study, resume)
    kept = _kept_records(out, runs) if resume else {}
    todo = [r for r in runs if r.run_id not in kept]
    rows = {k: rec["row"] for k, rec in kept.items()}
    heavy = {k: rec.get("heavy_files") or {} for k, rec in kept.items()}
    grid_keys = list(study.grid)
    write_results(out, [rows[r.run_id] for r in runs if r.run_id in rows], grid_keys)
    address = address or os.environ.get("RAY_ADDRESS") or None
    if todo:
        pool = _pool_for(study, out) if study.kind == "campaign" else None
        _init_ray(ray, address, num_cpus, ray_temp_dir)
        try:
            _dispatch(
                ray,
                study,
                out,
                todo,
                rows,
                heavy,
                runs,
                grid_keys,
                pool,
                max_parallel,
                collect,
                progress,
                address,
                workers_per_run,
            )
        finally:
            ray.shutdown()
    from planecal.study.report import write_study_report

    final = [rows[r.run_id] for r in runs]
    lost_files = [r.run_id for r in runs if heavy.get(r.run_id, {}).get("state") == "lost"]
    write_study_report(out, study, final, heavy_lost=lost_files)
    return final


def study_key(out: Path, study: Study) -> str:
    """Names this study's folders on the workers (one per driver host and output folder)."""
    return f"{study.name}-{input_hash(socket.gethostname(), str(out.resolve()))}"


def _claim(out: Path, study: Study, resume: bool) -> None:
    if out.exists() and not out.is_dir():
        raise PlanecalError(f"--out {out} exists and is not a directory")
    marker = out / "study.json"
    if marker.is_file() and not resume:
        raise PlanecalError(
            f"--out {out} already holds a study; pass --resume to continue it "
            "or choose another folder"
        )
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(
        marker,
        json.dumps(
            {
                "name": study.name,
                "description": study.description,
                "kind": study.kind,
                "study_file": str(study.path),
                "seeds": list(study.seeds),
                "grid": {k: list(v) for k, v in study.grid.items()},
                "runs": len(study.runs()),
            },
            indent=1,
        )
        + "\n",
    )


def _kept_records(out: Path, runs: list[RunConfig]) -> dict[str, dict]:
    """Records of the runs already finished (status ok) with the same inputs, whole."""
    kept = {}
    for r in runs:
        rec = read_kept(out, r)
        if rec is not None:
            kept[r.run_id] = rec
    return kept


def _pool_for(study: Study, out: Path) -> dict | None:
    """Build (or take from the cache) the candidate pool once, here, with every core, and ship
    it to the workers through Ray's object store (no shared filesystem needed).

    Only a study whose runs all share one ``[candidates]`` table and bench gets one; otherwise
    each run builds its own on its node.
    """
    from planecal.sim.candidates.cache import POOL_FILE, STATS_FILE, build_pool, pool_key

    scenarios = [r.campaign_scenario() for r in study.runs()]
    first = scenarios[0]
    if any((s.candidates, s.bench) != (first.candidates, first.bench) for s in scenarios):
        return None
    bench = first.bench.bench()
    where = out / "pool"
    print(
        f"candidate pool: {first.candidates.per_chain} per chain (cached under the source "
        "key once built)",
        file=sys.stderr,
    )
    build_pool(first.candidates, where, bench, progress=True)
    return {
        "key": pool_key(first.candidates, bench),
        "files": {n: (where / n).read_bytes() for n in (POOL_FILE, STATS_FILE)},
    }


def _init_ray(ray, address, num_cpus, temp_dir) -> None:
    env = {"env_vars": {"OPENBLAS_NUM_THREADS": "1"}}
    kwargs = dict(runtime_env=env, logging_level="WARNING", log_to_driver=False)
    try:
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(
                address="local",
                num_cpus=num_cpus or os.cpu_count(),
                include_dashboard=False,
                object_store_memory=200 * 1024**2,
                _temp_dir=temp_dir,
                **kwargs,
            )
    except Exception as e:  # AuthenticationError, ConnectionError: no common public base
        text = _one_line(e)
        if "auth" in type(e).__name__.lower() or "token" in text.lower():
            raise PlanecalError(
                f"the Ray cluster at {address} refused this driver's "
                "authentication token: point RAY_AUTH_TOKEN_PATH at the "
                f"head's token file (Ray said: {text})"
            ) from None
        if isinstance(e, ConnectionError):
            raise PlanecalError(f"cannot reach the Ray cluster at {address}: {text}") from None
        raise


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return text[:300] + ("..." if len(text) > 300 else "")


def _dispatch(
    ray,
    study,
    out,
    todo,
    rows,
    heavy,
    runs,
    grid_keys,
    pool,
    max_parallel,
    collect,
    progress,
    address,
    workers_per_run=CPUS_PER_RUN,
) -> None:
    """Run ``todo`` as Ray tasks, at most ``max_parallel`` at once; store each as it finishes
    (into ``rows`` and ``heavy``: run id -> its record's heavy_files), rerun lost ones, and
    mark the heavy files of runs whose node died."""
    from tqdm import tqdm

    from planecal.study.worker import execute_run

    cpus = workers_per_run if study.kind == "campaign" else CPUS_PER_RUN
    # no retries by Ray: the driver reruns a lost run itself, and so knows and records it
    task = ray.remote(execute_run).options(num_cpus=cpus, max_retries=0, retry_exceptions=False)
    pool_ref = ray.put(pool) if pool is not None else None
    key = study_key(out, study)
    limit = max_parallel or len(todo)
    pending: dict = {}  # Ray ObjectRef -> (RunConfig, start time [s])
    waiting = list(todo)
    attempts: dict[str, list[dict]] = {}  # run id -> its lost attempts so far
    nodes = NodeWatch(ray)
    node_deaths(out, nodes.poll(), heavy, known=True)  # resumed: nodes that died since
    failures = sum(r["status"] != "ok" for r in rows.values())
    where = address or "local Ray"
    bar = tqdm(
        total=len(runs),
        initial=len(rows),
        desc=f"study {study.name} ({where})",
        unit="run",
        file=sys.stderr,
        disable=not progress or None,
        dynamic_ncols=True,
    )
    bar.set_postfix_str(f"failed {failures}")
    log = progress and bar.disable  # no bar (stderr is not a terminal): a line per run
    t0, done_here = time.time(), 0
    try:
        while waiting or pending:
            while waiting and len(pending) < limit:
                spec = waiting.pop(0)
                job = {
                    "run_id": spec.run_id,
                    "kind": study.kind,
                    "seed": spec.seed,
                    "scenario": spec.scenario,
                    "roundtrip": spec.roundtrip,
                    "study_key": key,
                    "collect": collect,
                    "workers": cpus,
                }
                pending[task.remote(job, pool_ref)] = (spec, time.time())
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
            node_deaths(out, nodes.poll(every_s=POLL_S), heavy)
            if not ready:
                continue
            ref = ready[0]
            spec, started = pending.pop(ref)
            try:
                result = ray.get(ref)
            except ray.exceptions.RayError as e:
                result = {
                    "status": _status_of(ray, e),
                    "error": f"{type(e).__name__}: {_one_line(e)}",
                    "worker": None,
                    "seconds": time.time() - started,
                }
                nodes.suspect(e)
                tried = attempts.setdefault(spec.run_id, [])
                if result["status"] == "lost" and len(tried) < MAX_RETRIES:
                    tried.append({k: result[k] for k in ("status", "error", "seconds")})
                    warnings.warn(
                        f"run {spec.run_id} lost its worker ({type(e).__name__}); rerunning "
                        f"it (attempt {len(tried) + 1} of {MAX_RETRIES + 1})",
                        StudyWarning,
                        stacklevel=1,
                    )
                    waiting.insert(0, spec)
                    continue
            row, rec = _store(out, spec, result, grid_keys, attempts.get(spec.run_id, []))
            rows[spec.run_id], heavy[spec.run_id] = row, rec["heavy_files"]
            if rec["heavy_files"].get("node_id") in nodes.dead:  # died before its result came
                node_deaths(out, [rec["heavy_files"]["node_id"]], heavy, known=True)
            failures += row["status"] != "ok"
            write_results(out, [rows[r.run_id] for r in runs if r.run_id in rows], grid_keys)
            bar.set_postfix_str(f"failed {failures}")
            bar.update(1)
            done_here += 1
            if log:
                left = len(waiting) + len(pending)
                eta = (time.time() - t0) / done_here * left
                print(
                    f"study {study.name}: {len(rows)}/{len(runs)} runs, {failures} failed; "
                    f"{spec.run_id} {row['status']} in {time.time() - started:.0f} s; "
                    f"ETA {eta / 60:.0f} min",
                    file=sys.stderr,
                    flush=True,
                )
        node_deaths(out, nodes.settle(), heavy)
    finally:
        bar.close()


def _status_of(ray, e: Exception) -> str:
    """lost: the run's worker or node died more often than retried; error: anything else that
    kept the task from returning (the run's own exceptions come back as results)."""
    x = ray.exceptions
    lost = (x.WorkerCrashedError, x.NodeDiedError, x.ObjectLostError, x.OutOfMemoryError)
    return "lost" if isinstance(e, lost) else "error"


def _store(
    out: Path, spec: RunConfig, result: dict, grid_keys, attempts: list[dict]
) -> tuple[dict, dict]:
    """Write one run's folder and record (`planecal.study.record`); its row and record."""
    if result["status"] == "ok":
        row = row_from_report(spec.run_id, result["report"], grid_keys)
    else:
        row = failed_row(spec.run_id, spec.seed, result["status"], result["error"], spec.overrides)
    record = new_record(spec, row, result, attempts)
    write_run_folder(out, record, result.get("files", {}))
    return row, record
