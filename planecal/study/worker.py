"""What one Ray task does on its worker: run a campaign or a round trip, send its report back.

No shared filesystem is assumed: the task works in a folder on its own node, returns report.json
and the light files (report.md, figures, stage records, contact summaries) to the driver, and
leaves the heavy ones (recording.rrd, the URDFs, the .npz arrays) there unless asked to collect
them, and says which (``left_on_node``) and on which Ray node. A run that raises returns its
error instead of raising, so the study goes on; only a lost worker makes the task fail, and the
driver reruns it.
"""

from __future__ import annotations

import os
import shutil
import socket
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING

from planecal.core.atomic import atomic_file
from planecal.core.paths import cache_root

if TYPE_CHECKING:
    from planecal.scenario import Scenario

HEAVY_SUFFIXES = (".rrd", ".urdf", ".npz")
"""Files that stay on the worker unless ``--collect``: the recording, the three URDFs, the
arrays (pool copy, contact time series, identification)."""
MAX_FILE_BYTES = 200 * 1024 * 1024


def worker_root() -> Path:
    """Where runs work on a node: ``$PLANECAL_CACHE/study_runs`` (or ``~/.cache/planecal``)."""
    return cache_root() / "study_runs"


def execute_run(job: dict, pool: dict | None = None) -> dict:
    """Run ``job`` (built by `planecal.study.engine`) and return its outcome.

    Args:
        job: run_id, kind, seed, scenario or roundtrip config, study_key, collect, workers
            (the processes a campaign plays its contacts on; default 1).
        pool: the driver's candidate pool ({"key", "files": {name: bytes}}) for a campaign:
            installed into this node's pool cache when this node computes the same cache key
            (same code and libraries), so the campaign's pool stage is a cache hit.
    """
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    work = worker_root() / job["study_key"] / job["run_id"]
    t0 = time.perf_counter()
    where = {
        "node": socket.gethostname(),
        "node_id": _ray_node_id(),
        "dir": str(work),
        "pid": os.getpid(),
    }
    try:
        if job["kind"] == "roundtrip":
            from planecal.campaign.workdir import WorkDir
            from planecal.study.roundtrip_run import run_roundtrip

            shutil.rmtree(work, ignore_errors=True)  # a round trip starts afresh
            work.mkdir(parents=True)
            report = run_roundtrip(job["roundtrip"], job["seed"], work)
            WorkDir(work).write_json("report.json", report)
        else:
            from planecal.campaign import run_campaign

            if pool is not None:
                _install_pool(job["scenario"], pool)
            _clear_stale_scratch(work, job["scenario"], job["seed"])
            report = run_campaign(
                job["scenario"], work, seed=job["seed"], resume=True, workers=job.get("workers", 1)
            )  # the CPUs the task reserved
            from planecal.campaign.folder import CampaignFolder

            folder = CampaignFolder(work)  # the report as written (JSON types), as a reader
            report = folder.require(folder.report(), "report.json")
    except Exception as e:  # the run failed; the study goes on and records why
        return {
            "status": "error",
            "error": f"{type(e).__name__}: {e}",
            "traceback": traceback.format_exc(limit=8),
            "worker": where,
            "seconds": time.perf_counter() - t0,
        }
    files, left = _files(work, job["collect"])
    if not left:
        shutil.rmtree(work, ignore_errors=True)  # all of it is in the driver's folder now
        where["dir"] = None
    return {
        "status": "ok",
        "report": report,
        "files": files,
        "left_on_node": left,
        "worker": where,
        "seconds": time.perf_counter() - t0,
    }


def _clear_stale_scratch(work: Path, scenario: Scenario, seed: int) -> None:
    """Empty this run's scratch folder when it holds another campaign than the one asked for.

    The folder belongs to the study (its run id names a grid point, not the scenario's
    content), so a study resumed after its scenario was edited would otherwise find the old
    campaign there, which ``--resume`` rightly refuses to mix with the new one.
    """
    from planecal.campaign.folder import CampaignFolder
    from planecal.campaign.identity import identity
    from planecal.campaign.integrity import CorruptRecord

    if not work.is_dir():
        return
    try:
        held = CampaignFolder(work).identity()
    except CorruptRecord:
        held = None
    want = identity(scenario, seed)
    if held is None or any(held.get(k) != want[k] for k in ("scenario_sha256", "seed", "format")):
        shutil.rmtree(work, ignore_errors=True)


def _ray_node_id() -> str | None:
    """The Ray node this task runs on (None outside a Ray worker)."""
    try:
        import ray

        return ray.get_runtime_context().get_node_id() if ray.is_initialized() else None
    except ImportError:
        return None


def _files(work: Path, collect: bool) -> tuple[dict[str, bytes], dict[str, int]]:
    """The files sent back (relative path -> content), and those left here (-> size [B]):
    the heavy ones unless ``collect``, and any over `MAX_FILE_BYTES`."""
    sent, left = {}, {}
    for p in sorted(work.rglob("*")):
        if not p.is_file() or p.suffix == ".tmp":
            continue
        rel, size = str(p.relative_to(work)), p.stat().st_size
        if (p.suffix in HEAVY_SUFFIXES and not collect) or size > MAX_FILE_BYTES:
            left[rel] = size
        else:
            sent[rel] = p.read_bytes()
    return sent, left


def _install_pool(scenario, pool: dict) -> None:
    from planecal.sim.candidates.cache import POOL_FILE, STATS_FILE, pool_key

    if pool_key(scenario.candidates, scenario.bench.bench()) != pool["key"]:
        return  # other code or libraries here: this node builds its own pool
    entry = cache_root() / "candidates" / pool["key"]
    if (entry / POOL_FILE).is_file() and (entry / STATS_FILE).is_file():
        return
    for name in (STATS_FILE, POOL_FILE):  # the pool file last: it marks the entry complete
        with atomic_file(entry / name) as f:
            f.write(pool["files"][name])
