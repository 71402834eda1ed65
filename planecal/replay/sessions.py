"""The table of each recording session of a replay: where the robot stood that day.

Each logged file is one session (FIGAROH's data notes: the left chain's training and held-out
logs were recorded on different days; every file holds one recording). Between sessions the
real robot is placed in front of the table again, on another patch of the floor, so the table
sits at another height and tilt under its soles; the calibration's training table is the
first training session's. With ``[experiment] session_table_z_sigma_mm`` or
``session_table_tilt_sigma_deg`` > 0, every session but the first training file plays on a
table moved from the truth's by a seeded draw: ``(z, roll, pitch)`` added to the truth's
(shared) table-plane error, so the MuJoCo table of that session's scene is
``nominal @ tilt_error(truth terms + draw)``. Both at 0: no draw, one scene, the replay of
before bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from planecal.models.parameters import PLANE_COMPONENTS

SESSION_STREAM = 0x5E55
"""Spawn key of the sessions' table draws (seeded by the truth's seed, apart from its own)."""


@dataclass(frozen=True)
class Session:
    """One recording session: the logged file, its postures and its table's offset.

    Attributes:
        role: "train" or "validation".
        file_index: which of the role's files.
        rows: the postures of this session (indices into the replay's postures).
        table_offset: (z [m], roll [rad], pitch [rad]) added to the truth's table-plane error.
    """

    role: str
    file_index: int
    rows: tuple[int, ...]
    table_offset: tuple[float, float, float]

    def to_json_dict(self) -> dict:
        """contacts.json's entry: the file and the offset in mm and deg."""
        z, roll, pitch = self.table_offset
        return {
            "role": self.role,
            "file_index": self.file_index,
            "postures": len(self.rows),
            "table_offset": {
                "z_mm": 1e3 * z,
                "roll_deg": float(np.degrees(roll)),
                "pitch_deg": float(np.degrees(pitch)),
            },
        }


def replay_sessions(postures: Sequence, experiment, seed: int) -> list[Session]:
    """The sessions of ``postures`` (one per logged file, training files first), each with its
    table offset: 0 for the first training file (the truth's table), else drawn from
    N(0, ``session_table_z_sigma_mm``) in height and N(0, ``session_table_tilt_sigma_deg``)
    about each of the plane's axes, from a stream of ``seed`` and the session's rank."""
    keys: dict[tuple[str, int], list[int]] = {}
    for i, p in enumerate(postures):
        keys.setdefault((p.role, p.file_index), []).append(i)
    order = sorted(keys, key=lambda k: (k[0] != "train", k[0], k[1]))
    sigma = np.array(
        [
            1e-3 * experiment.session_table_z_sigma_mm,
            np.radians(experiment.session_table_tilt_sigma_deg),
            np.radians(experiment.session_table_tilt_sigma_deg),
        ]
    )
    out = []
    for rank, k in enumerate(order):
        if rank == 0 or not np.any(sigma > 0):
            offset = np.zeros(3)
        else:
            rng = np.random.default_rng(np.random.SeedSequence([seed, SESSION_STREAM, rank]))
            offset = sigma * rng.standard_normal(3)
        z, roll, pitch = (float(v) for v in offset)
        out.append(Session(k[0], k[1], tuple(keys[k]), (z, roll, pitch)))
    return out


def session_truth(values: Mapping[str, float], offset: Sequence[float]) -> dict[str, float]:
    """The truth's values with ``offset`` (z [m], roll, pitch [rad]) added to the table-plane
    error of both chains (one table); an all-zero offset returns them unchanged."""
    out = dict(values)
    if not np.any(np.asarray(offset) != 0):
        return out
    for side in ("left", "right"):
        for c, d in zip(PLANE_COMPONENTS, offset):
            k = f"{side}_plane.{c}"
            out[k] = out.get(k, 0.0) + float(d)
    return out
