"""The one JSON encoder and the one input hash of planecal.

Every JSON file and printout goes through `to_jsonable` (numpy values, paths, dataclasses,
non-finite floats), and every "have the inputs changed?" key (a campaign stage's fingerprint, a
study run's, a candidate pool's cache key) is `input_hash` of JSON-able parts, so that two equal
inputs always give one key, whoever asks. `file_digest` is what a record that vouches for a
file (a campaign record, a pool cache entry) says of it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np


def to_jsonable(o):
    """``o`` with numpy values, paths and dataclasses turned into JSON types, recursively.

    A Python float NaN becomes ``null`` and an infinity +-1e308; a numpy scalar becomes its
    Python value as it is (the campaign records have always been written so).
    """
    if dataclasses.is_dataclass(o) and not isinstance(o, type):
        return to_jsonable(dataclasses.asdict(o))
    if isinstance(o, dict):
        return {str(k): to_jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [to_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return to_jsonable(o.tolist())
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, float) and not np.isfinite(o):
        return None if np.isnan(o) else (1e308 if o > 0 else -1e308)
    return o


def dumps(obj, indent: int | None = 1) -> str:
    """Strict JSON text of ``obj`` (through `to_jsonable`)."""
    return json.dumps(to_jsonable(obj), indent=indent)


def input_hash(*parts, length: int = 16) -> str:
    """Short stable hex digest of JSON-able ``parts`` (dict keys sorted): equal inputs, one key."""
    text = json.dumps(to_jsonable(parts), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def file_digest(path: str | Path) -> dict:
    """``{"bytes", "sha256"}`` of a file (read in 1 MiB blocks): what a record that vouches
    for a file says of it (campaign records, the pool cache)."""
    path = Path(path)
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return {"bytes": path.stat().st_size, "sha256": h.hexdigest()}
