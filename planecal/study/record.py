"""runs/<run_id>/run.json: a finished run's record, written with its folder, checked on read.

The record holds the run's row, where it ran, the attempts that lost their worker before it,
what became of the heavy files it left on its node (`HEAVY_STATES`), and the size and sha256
of every file of the run's folder. ``--resume`` keeps a run only while its record reads back
whole, with the same inputs, status ok and every file as recorded; a damaged record or file is
a `StudyWarning` naming the file, and the run is rerun (a run is deterministic: the same row).
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
import warnings
from pathlib import Path

from planecal.core.atomic import atomic_file, atomic_write_text

RUN_FILE = "run.json"
RECORD_VERSION = 1
"""Bumped when the record's layout changes; a record of another version is rerun. Records
written before the version existed (no ``version`` key) are read without the file check."""
HEAVY_STATES = ("none", "on_node", "lost")
"""What ``heavy_files.state`` of a record says: none: every file of the run is in its folder
here; on_node: ``heavy_files.files`` stayed on node ``node_id`` in ``dir`` (no --collect, or
over the size the worker sends back); lost: that node died after the run finished, and its
files with it (the row stands; delete runs/<run_id>/ and --resume to compute them again)."""
_KEYS = ("run_id", "fingerprint", "row")


class StudyWarning(UserWarning):
    """A study's record or node went wrong and the study goes on: a damaged run record (the
    run is rerun), a lost worker (the run is retried), a dead node (its files are marked)."""


def file_entry(data: bytes) -> dict:
    """``{"bytes", "sha256"}`` of a file's content, as the record lists it."""
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def new_record(spec, row: dict, result: dict, attempts: list[dict]) -> dict:
    """The record of run ``spec`` (a RunConfig) from its outcome ``result`` (the worker's)."""
    worker = result.get("worker") or {}
    left = result.get("left_on_node") or {}
    heavy = {"state": "on_node" if left else "none", "files": left}
    if left:
        heavy.update(node_id=worker.get("node_id"), dir=worker.get("dir"))
    return {
        "version": RECORD_VERSION,
        "run_id": spec.run_id,
        "seed": spec.seed,
        "overrides": spec.overrides,
        "fingerprint": spec.fingerprint(),
        "row": row,
        "worker": worker or None,
        "attempts": attempts,
        "heavy_files": heavy,
        "files": {rel: file_entry(data) for rel, data in sorted(result.get("files", {}).items())},
        "task_seconds": result.get("seconds"),
        "finished_at": time.time(),
        "traceback": result.get("traceback"),
    }


def write_run_folder(out: Path, record: dict, files: dict[str, bytes]) -> None:
    """``out/runs/<run_id>/`` with ``files`` and run.json, built beside and renamed into
    place (a reader sees the old folder or the new one, never a mix)."""
    run_id = record["run_id"]
    final = out / "runs" / run_id
    tmp = out / "runs" / f".{run_id}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    for rel, data in files.items():
        with atomic_file(tmp / rel) as f:
            f.write(data)
    atomic_write_text(tmp / RUN_FILE, json.dumps(record, indent=1))
    if final.exists():
        old = out / "runs" / f".{run_id}.old"
        shutil.rmtree(old, ignore_errors=True)
        final.rename(old)
        tmp.rename(final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(final)


def read_kept(out: Path, spec) -> dict | None:
    """The record of run ``spec`` if ``--resume`` may keep it (see the module docstring);
    None otherwise, with a `StudyWarning` naming the file when it is damaged."""
    path = out / "runs" / spec.run_id / RUN_FILE
    if not path.is_file():
        return None
    try:
        rec = json.loads(path.read_bytes())
        damage = _record_damage(rec, spec)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        damage = f"not a readable run record ({type(e).__name__}: {e})"
    if damage is None:
        if rec["fingerprint"] != spec.fingerprint() or rec["row"].get("status") != "ok":
            return None  # other inputs, or a run that failed: it runs again, as it should
        damage = _file_damage(path.parent, rec)
    if damage is not None:
        warnings.warn(f"{path}: {damage}; rerunning {spec.run_id}", StudyWarning, stacklevel=2)
        return None
    return rec


def _record_damage(rec, spec) -> str | None:
    if not isinstance(rec, dict) or any(k not in rec for k in _KEYS):
        return "not a complete run record (want an object with " + ", ".join(_KEYS) + ")"
    if rec.get("version", RECORD_VERSION) != RECORD_VERSION:
        return f"a run record of version {rec['version']!r}, not {RECORD_VERSION}"
    if rec["run_id"] != spec.run_id or not isinstance(rec["row"], dict):
        return f"not the record of run {spec.run_id}"
    if not isinstance(rec.get("files", {}), dict):
        return "its files list is not an object"
    return None


def _file_damage(folder: Path, rec: dict) -> str | None:
    """Why a file of the run's folder is not the one its record lists (None: all are)."""
    for rel, want in rec.get("files", {}).items():
        p = folder / rel
        if not p.is_file():
            return f"{rel} is missing"
        data = p.read_bytes()
        if not isinstance(want, dict) or file_entry(data) != want:
            return f"{rel} is not the file it recorded ({len(data)} bytes, or its sha256 differs)"
    return None


def mark_heavy_lost(out: Path, run_id: str, node_id: str) -> bool:
    """Record that the heavy files of ``run_id`` died with node ``node_id``; True if its
    record said they were there (and now says they are lost)."""
    path = out / "runs" / run_id / RUN_FILE
    rec = json.loads(path.read_text())
    heavy = rec.get("heavy_files") or {}
    if heavy.get("state") != "on_node" or heavy.get("node_id") != node_id:
        return False
    heavy.update(
        state="lost",
        lost_noticed_at=time.time(),
        note=f"node {node_id} died after this run finished; these files were on it",
    )
    atomic_write_text(path, json.dumps(rec, indent=1))
    return True
