"""The campaign folder's writer: atomic JSON/npz writes and finished-stage records.

A stage is finished when ``DIR/stages/<stage>.json`` exists: it holds the stage's result and
the fingerprint of the inputs it was computed from; ``--resume`` reuses a finished stage only
when the fingerprint still matches. Records are sealed (`write_record`: the sha256 of their
content and of the files they vouch for, `planecal.campaign.integrity`). What is written is read
back by `planecal.campaign.folder.CampaignFolder`, the one reader.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from planecal.campaign.integrity import sealed
from planecal.core.atomic import atomic_savez, atomic_write_text
from planecal.core.errors import PlanecalError
from planecal.core.jsonio import dumps


class WorkDir:
    """``DIR`` of one campaign."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if self.root.exists() and not self.root.is_dir():
            raise PlanecalError(f"--out {self.root} exists and is not a directory")
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / "stages").mkdir(exist_ok=True)

    def path(self, *parts: str) -> Path:
        """A path inside the folder, its parent folder created."""
        p = self.root.joinpath(*parts)
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def write_json(self, rel: str, obj) -> Path:
        """Write ``obj`` as JSON at ``rel`` (atomically)."""
        p = self.path(rel)
        atomic_write_text(p, dumps(obj, indent=1) + "\n")
        return p

    def write_record(self, rel: str, obj: dict, files: Sequence[str] = ()) -> Path:
        """Write the record ``obj`` at ``rel`` (atomically), sealed: with the sha256 of its
        content and of ``files`` (relative paths; those that exist), which it vouches for."""
        return self.write_json(rel, sealed(obj, self.root, files))

    def write_npz(self, rel: str, arrays: dict) -> Path:
        """Write ``arrays`` as an npz at ``rel`` (atomically)."""
        p = self.path(rel)
        atomic_savez(p, arrays)
        return p

    def finish(self, stage: str, key: str, result: dict, files: Sequence[str] = ()) -> dict:
        """Record ``stage`` finished from inputs ``key`` (``stages/<stage>.json``), vouching
        for the ``files`` it wrote; the record."""
        rec = {"key": key, **result}
        self.write_record(f"stages/{stage}.json", rec, files)
        return rec

    def clear_stages(self) -> None:
        """Forget every finished stage."""
        for p in (self.root / "stages").glob("*.json"):
            p.unlink()

    def clear(self) -> None:
        """Forget every finished stage, contact and validation hold (a replay without
        --resume; a campaign refuses a folder that is not new or empty instead)."""
        self.clear_stages()
        for sub in ("contacts", "validation"):
            for p in (self.root / sub).glob("*"):
                p.unlink()
