"""Which Ray nodes died during a study: the GCS's node table, polled by the driver.

Without ``--collect`` a finished run's heavy files stay on its node; when the GCS marks that
node dead they are gone, and the driver says so in those runs' records
(`planecal.study.record.mark_heavy_lost`). A run in flight on it fails with a lost worker and
the driver reruns it. The GCS marks a drained node dead at once, a crashed one only once its
health checks fail (Ray's defaults: about 15 s), and a run can fail with ``NodeDiedError``
before that: at the end of a study the driver waits up to `SETTLE_S` for the nodes those
errors name.
"""

from __future__ import annotations

import re
import time
import warnings
from pathlib import Path

from planecal.study.record import StudyWarning, mark_heavy_lost

NODE_ID = re.compile(r"node ID: ([0-9a-f]{56})")
"""How Ray 2.x's NodeDiedError names the node (it has no attribute for it)."""
SETTLE_S = 30.0
"""The longest the driver waits, after the last run, for the GCS to mark dead the nodes that
a NodeDiedError named (a crashed raylet fails 5 health checks 3 s apart by default)."""
POLL_S = 2.0
"""The driver reads the node table at least this often [s] while runs are in flight."""


class NodeWatch:
    """The dead nodes of the cluster the driver joined, from ``ray.nodes()``."""

    def __init__(self, ray):
        """Start watching; `poll` then first reports the nodes already dead."""
        self._ray = ray
        self.dead: set[str] = set()
        self.suspects: set[str] = set()
        self._last = -float("inf")

    def poll(self, every_s: float = 0.0) -> list[str]:
        """The ids of the nodes marked dead since the last poll (the GCS keeps dead nodes in its
        table, so the first poll of a resumed study finds the deaths it missed); nothing if the
        last poll was less than ``every_s`` ago (the table is one request to the GCS)."""
        if time.monotonic() - self._last < every_s:
            return []
        self._last = time.monotonic()
        table = self._ray.nodes()
        dead = {n["NodeID"] for n in table if not n.get("Alive", True)}
        new = sorted(dead - self.dead)
        self.dead |= dead
        self.suspects -= dead
        return new

    def suspect(self, error: BaseException) -> None:
        """Note the node a NodeDiedError names, which the GCS may not have marked dead yet."""
        self.suspects.update(n for n in NODE_ID.findall(str(error)) if n not in self.dead)

    def settle(self, timeout_s: float = SETTLE_S) -> list[str]:
        """Poll until every suspect is marked dead, or ``timeout_s``; the newly dead ids."""
        new = self.poll()
        deadline = time.monotonic() + timeout_s
        while self.suspects and time.monotonic() < deadline:
            time.sleep(0.5)
            new += self.poll()
        return new


def node_deaths(out: Path, dead: list[str], heavy: dict[str, dict], known=False) -> None:
    """Mark lost, in their run.json, the heavy files of the finished runs on the ``dead``
    nodes (``heavy``: run id -> its record's heavy_files, updated); a warning per node, but
    for ``known`` deaths (before this driver joined) only where runs had files on it."""
    for node in dead:
        marked = [
            k
            for k, h in list(heavy.items())
            if h.get("state") == "on_node"
            and h.get("node_id") == node
            and mark_heavy_lost(out, k, node)
        ]
        for k in marked:
            heavy[k] = {**heavy[k], "state": "lost"}
        if known and not marked:
            continue
        some = ", ".join(marked[:3]) + (", ..." if len(marked) > 3 else "")
        warnings.warn(
            f"Ray node {node} died; "
            + (
                f"the heavy files of {len(marked)} finished run(s) were on it ({some}): "
                "their run.json says they are lost"
                if marked
                else "no finished run of this study had files on it"
            ),
            StudyWarning,
            stacklevel=1,
        )
