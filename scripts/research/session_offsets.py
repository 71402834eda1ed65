"""Per seed of a `planecal replay` run: the held-out session's table draw and what it did.

    .venv/bin/python scripts/research/session_offsets.py runs/lab10_left [runs/lab10_right]

For each seed: the table offset drawn for the held-out session (``contacts.json``'s
``sessions``; [experiment] ``session_table_*``), and per method the held-out z residuals' mean
and RMS [mm] (``seed_N/identify/<method>/identify.json``, the training table kept), then the
same for the real logs: how much of the held-out error is one offset per session.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

METHODS = ("plane", "map", "elastic")


def held_out(report: Path, side: str) -> tuple[float, float] | None:
    """(mean, RMS) of the held-out z residuals [mm] of one identify.json, None if missing."""
    if not report.exists():
        return None
    v = json.loads(report.read_text())[side]["validation"]["after"]
    return v["mean"]["z_mm"], v["rms"]["z_mm"]


def main(folders: list[str]) -> None:
    for folder in map(Path, folders):
        doc = json.loads((folder / "fidelity.json").read_text())
        side = doc["chain"]
        print(f"## {side} ({folder.name})")
        print(
            "| seed | held-out table offset z [mm] | "
            + " | ".join(f"{m} mean / RMS [mm]" for m in METHODS)
            + " |"
        )
        print("|---" * (2 + len(METHODS)) + "|")
        share = {m: [] for m in METHODS}
        for s in doc["seeds"]:
            c = json.loads((folder / f"seed_{s}" / "contacts.json").read_text())
            off = [x["table_offset"]["z_mm"] for x in c.get("sessions", [])[1:]]
            cells = []
            for m in METHODS:
                r = held_out(folder / f"seed_{s}" / "identify" / m / "identify.json", side)
                cells.append("-" if r is None else f"{r[0]:+.2f} / {r[1]:.2f}")
                if r is not None:
                    share[m].append(r[0] ** 2 / r[1] ** 2)
            print(f"| {s} | {', '.join(f'{o:+.2f}' for o in off)} | " + " | ".join(cells) + " |")
        real = [held_out(folder / "real" / "identify" / m / "identify.json", side) for m in METHODS]
        print(
            "| real | | "
            + " | ".join("-" if r is None else f"{r[0]:+.2f} / {r[1]:.2f}" for r in real)
            + " |"
        )
        print(
            "\nshare of the held-out mean square that is the mean offset, median over seeds: "
            + ", ".join(f"{m} {np.median(v):.0%}" for m, v in share.items() if v)
            + "; real: "
            + ", ".join(
                f"{m} {r[0] ** 2 / r[1] ** 2:.0%}" for m, r in zip(METHODS, real) if r is not None
            )
            + "\n"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
