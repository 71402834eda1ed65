"""On-disk cache of generated pools, under a key of everything that changes the result.

The key hashes the `CandidatesConfig`, the bench, the robot description files, the versions of
the numerical libraries and the source of the code that computes a pool. Root directory:
``$PLANECAL_CACHE`` or ``~/.cache/planecal``; a pool lives in ``candidates/<key>/`` with its
statistics and, while it is being generated, the checkpoint of its attempts.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import warnings
from pathlib import Path

import casadi as ca
import coal
import numpy as np
import pinocchio as pin

from planecal import models
from planecal.calib.design import pool as pool_file
from planecal.calib.design.pool import Pool, load_pool, save_pool
from planecal.core.atomic import atomic_file, exclusive_lock
from planecal.core.jsonio import file_digest, input_hash
from planecal.core.paths import cache_root
from planecal.models import SRDF_PATH, URDF_PATH, Bench
from planecal.sim.candidates.config import CandidatesConfig
from planecal.sim.candidates.generate import generate_pool
from planecal.sim.config import ContactConfig
from planecal.sim.planning.motion_types import MotionTimingConfig

POOL_FILE = "pool.npz"
STATS_FILE = "pool_stats.json"
CHECKPOINT_FILE = "attempts.partial.npz"
_SIM = Path(__file__).parents[1]
_SOURCES = [
    Path(__file__).parent,
    Path(pool_file.__file__),
    Path(models.__file__).parent,
    _SIM / "planning",
    _SIM / "vec.py",
]
"""The code a pool depends on: the generator, the pool file format, the robot models (with the
rigid transforms of `planecal.models.lie`), and the planning layer (`planecal.sim.planning`: the
contact-motion certificate, its planning model and whole-body IK, collision, support polygon and
stance) with the vector helpers it uses (`planecal.sim.vec`). Of `planecal.sim.config` the key
holds only the values the planner times a motion with (`MotionTimingConfig`), not the source: the
contact-phase options change no pool."""


def _source_digest() -> str:
    h = hashlib.sha256()
    for root in _SOURCES:
        files = sorted(root.rglob("*.py")) if root.is_dir() else [root]
        for f in files:
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def pool_key(config: CandidatesConfig, bench: Bench | None = None) -> str:
    """Hex digest naming a pool: config, bench, robot files, library versions, source code."""
    bench = bench or Bench()
    bench_doc = dataclasses.asdict(bench)
    if not bench.planes:
        del bench_doc["planes"]  # a table-only pool keeps the key it had before planes existed
    doc = {
        "config": config.to_json_dict(),
        "bench": bench_doc,
        "urdf": hashlib.sha256(URDF_PATH.read_bytes()).hexdigest(),
        "srdf": hashlib.sha256(SRDF_PATH.read_bytes()).hexdigest(),
        "versions": {
            "casadi": ca.__version__,  # type: ignore[attr-defined]  # not in its .pyi
            "pinocchio": pin.__version__,
            "coal": coal.__version__,
            "numpy": np.__version__,
        },
        "source": _source_digest(),
        "motion_timing": dataclasses.asdict(MotionTimingConfig.of(ContactConfig())),
    }
    return input_hash(doc, length=24)


def write_json(path: Path, obj: dict) -> None:
    """Atomic JSON write."""
    with atomic_file(path, "w") as f:
        json.dump(obj, f, indent=2)
        f.write("\n")


LOCK_FILE = "build.lock"
ENTRY_VERSION = 1
"""Version of a cache entry's layout: pool.npz, and pool_stats.json whose ``pool_file`` records
the pool file's format version, size and sha256 (an entry that disagrees is rebuilt)."""


class CacheWarning(UserWarning):
    """A cache entry could not be used (it is rebuilt), or another process holds it."""


def pool_file_digest(path: Path) -> dict:
    """``{"entry_version", "format_version", "bytes", "sha256"}`` of a pool file."""
    return {
        "entry_version": ENTRY_VERSION,
        "format_version": pool_file.POOL_FORMAT_VERSION,
        **file_digest(path),
    }


def entry_lock(entry: Path, what: str = "the candidate pool"):
    """Hold the exclusive lock of a cache entry (`planecal.core.atomic.exclusive_lock` on
    ``entry/build.lock``): one process builds an entry while the others wait for it, then read
    what it wrote. Waiting is announced by a `CacheWarning`."""
    entry.mkdir(parents=True, exist_ok=True)
    return exclusive_lock(
        entry / LOCK_FILE,
        on_wait=lambda: warnings.warn(
            CacheWarning(f"another process is building {what} in {entry}; waiting for it"),
            stacklevel=4,
        ),
    )


def read_entry(entry: Path) -> tuple[Pool, dict] | None:
    """The cached pool and its statistics, or None: absent, or unusable (truncated, corrupt,
    of another version, or not the file its statistics describe), with a warning."""
    pool_path, stats_path = entry / POOL_FILE, entry / STATS_FILE
    if not (pool_path.is_file() and stats_path.is_file()):
        return None
    try:
        stats = json.loads(stats_path.read_text())
        if not isinstance(stats, dict):
            raise ValueError(f"{STATS_FILE} holds no statistics")
        recorded = stats.pop("pool_file", None)
        if recorded is not None and recorded != pool_file_digest(pool_path):
            raise ValueError(
                f"{POOL_FILE} is not the file {STATS_FILE} describes (size or "
                "sha256 differ, or another entry version)"
            )
        return load_pool(pool_path), stats
    except (OSError, ValueError) as e:  # PlanecalError and JSONDecodeError are ValueErrors
        warnings.warn(
            CacheWarning(f"cached candidate pool {entry} is unusable ({e}); rebuilding it"),
            stacklevel=3,
        )
        return None


def build_pool(
    config: CandidatesConfig,
    out_dir: str | Path,
    bench: Bench | None = None,
    workers: int | None = None,
    use_cache: bool = True,
    progress: bool = True,
) -> tuple[Pool, dict]:
    """The pool of ``config`` in ``out_dir`` (pool.npz + pool_stats.json), from the cache if there.

    A cache entry that cannot be used (truncated, corrupt, not what its statistics describe) is
    rebuilt, with a `CacheWarning`. Processes that need the same entry at once build it once:
    the first holds the entry's lock (`entry_lock`) while the others wait, then read it.

    Returns:
        The pool and its statistics, with ``cache`` ("hit", "miss" or "off") and ``cache_key``.
    """
    bench = bench or Bench()
    out_dir = Path(out_dir)
    key = pool_key(config, bench)
    entry = cache_root() / "candidates" / key
    if use_cache:
        with entry_lock(entry):
            cached = read_entry(entry)
            if cached is not None:
                pool, stats = cached
                stats["cache"] = "hit"
            else:
                checkpoint = entry / CHECKPOINT_FILE
                pool, stats = generate_pool(config, bench, workers, progress, checkpoint)
                stats["cache_key"] = key
                (entry / STATS_FILE).unlink(missing_ok=True)  # never a pool with stale stats
                save_pool(entry / POOL_FILE, pool)
                write_json(
                    entry / STATS_FILE, dict(stats, pool_file=pool_file_digest(entry / POOL_FILE))
                )
                checkpoint.unlink(missing_ok=True)
                stats["cache"] = "miss"
    else:
        pool, stats = generate_pool(config, bench, workers, progress, None)
        stats["cache_key"] = key
        stats["cache"] = "off"
    out_dir.mkdir(parents=True, exist_ok=True)
    save_pool(out_dir / POOL_FILE, pool)
    write_json(out_dir / STATS_FILE, stats)
    return pool, stats
