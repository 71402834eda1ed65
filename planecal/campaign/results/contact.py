"""One played contact, typed from the worker that played it to the file that keeps it.

``contacts/<side>_<row>.json`` holds `ContactRecord.to_json_dict`: the campaign's bookkeeping
(``key``, ``rank``, ``replacement``, ``batch``, ``wall_s``, ``worker_pid``) then the play's
summary (`planecal.sim.ContactResult.to_json_dict`), in that order, as it always did.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

_HEAD = ("key", "side", "row", "rank", "replacement", "batch", "wall_s", "worker_pid")
_TYPED = ("success", "reason", "detail", "q_encoders", "truth", "ankle_wrenches", "sim_time_s")


@dataclass(frozen=True)
class ContactRecord:
    """A contact of the experiment: what the controller declared and recorded, what the truth
    says of it, and which batch of the campaign played it."""

    side: str
    row: int
    success: bool
    reason: str = ""
    detail: str = ""
    q_encoders: list[float] | None = None
    """The averaged encoders at the declared contact [rad] (None when it failed)."""
    truth: dict[str, Any] | None = None
    """The simulator's truth of the contact (``three_point``, ``z_mm``, ``tilt_deg``...)."""
    ankle_wrenches: dict[str, list[float]] | None = None
    sim_time_s: float | None = None
    key: str | None = None
    """Fingerprint of the inputs it was played from (what ``--resume`` checks)."""
    rank: int | None = None
    replacement: bool | None = None
    batch: int | None = None
    wall_s: float | None = None
    worker_pid: int | None = None
    details: dict[str, Any] = field(default_factory=dict)
    """The rest of the play's summary (``wrench_mean``, ``wall_time_s``...)."""
    order: tuple[str, ...] = ()
    """The play summary's keys in their order (so the JSON is written as it was read)."""

    @property
    def stem(self) -> str:
        """File stem of its records under ``contacts/``."""
        return f"{self.side}_{self.row:05d}"

    @property
    def three_point(self) -> bool | None:
        """What the truth says: all three fingertips on the table (None: no truth)."""
        return None if not self.truth else self.truth.get("three_point")

    @property
    def plane(self) -> str:
        """The contact plane it was played on ("table" unless its summary names another)."""
        return str(self.details.get("plane", "table"))

    @property
    def usable(self) -> bool:
        """Declared good and recorded (what the identification may use)."""
        return self.success and self.q_encoders is not None

    def played(
        self, key: str, rank: int, batch: int, wall_s: float, worker_pid: int
    ) -> ContactRecord:
        """This play's record as the campaign keeps it (its bookkeeping added)."""
        return dataclasses.replace(
            self,
            key=key,
            rank=rank,
            replacement=batch > 0,
            batch=batch,
            wall_s=wall_s,
            worker_pid=worker_pid,
        )

    def to_json_dict(self) -> dict:
        """``contacts/<stem>.json``: the bookkeeping, then the play's summary in its order."""
        out: dict = {}
        for k in _HEAD:
            v = getattr(self, k)
            if v is not None or k in ("side", "row"):
                out[k] = v
        for k in self.order or (*_TYPED, *self.details):
            if k in _HEAD:
                continue
            out[k] = getattr(self, k) if k in _TYPED else self.details[k]
        return out

    @classmethod
    def from_json_dict(cls, d: dict) -> ContactRecord:
        """Read back from `to_json_dict`'s form."""
        typed: dict[str, Any] = {k: d[k] for k in _TYPED if k in d}
        head: dict[str, Any] = {k: d.get(k) for k in _HEAD[2:] if k != "row"}
        return cls(
            side=d["side"],
            row=int(d["row"]),
            **typed,
            **head,
            key=d.get("key"),
            details={k: v for k, v in d.items() if k not in _HEAD and k not in _TYPED},
            order=tuple(k for k in d if k not in _HEAD or k == "side"),
        )
