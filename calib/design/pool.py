"""The candidate posture pool file: one npz (no pickles) holding both chains' candidates.

Written by the candidate generator (`planecal.sim.candidates`), read by selection and
identification,
which need nothing of the generator: this module is numpy only. Rows are candidates; every array
is numeric or a fixed-width unicode string, so ``numpy.load(..., allow_pickle=False)`` reads it.
"""

from __future__ import annotations

import zipfile
import zlib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import NamedTuple

import numpy as np

from planecal.core.atomic import atomic_file
from planecal.core.errors import DataError, PlanecalError
from planecal.models import CHAIN_NAMES, TABLE_PLANE, get_chain
from planecal.models.bench import PLANE_NAME

POOL_FORMAT_VERSION = 1


class ChainPostures(NamedTuple):
    """The candidates of one chain in chain joint order."""

    q: np.ndarray
    """(N_side, 15) joint angles [rad], foot -> hand (`planecal.models.Chain.joints`)."""
    rows: np.ndarray
    """(N_side,) row of each posture in the pool."""


@dataclass(frozen=True)
class Pool:
    """Candidate postures: the standing robot with one hand's contact frame on the table.

    Attributes:
        joint_names: (J,) the model's revolute joints in Pinocchio order (the columns of q).
        q: (N, J) joint angles [rad].
        base_pose: (N, 7) base_link in the world: xyz [m] + quaternion xyzw.
        chain: (N,) "left" or "right": whose hand touches the table.
        target: (N,) index into ``targets``.
        targets: (T, 2) target contact points [m] in the table-plane frame.
        target_chain: (T,) the chain each target belongs to.
        contact_offset: (N, 7) the contact frame in ``wrist_<side>_ft_tool_link`` (xyz + xyzw).
        plane: (4,) table height [m] and unit normal in the world.
        ik_residual: (N,) largest IK equality violation [m, rad].
        com_margin_m: (N,) distance of the CoM projection inside the support polygon [m].
        clearance_m: (N,) smallest distance between bodies (fingertips-table excluded) [m].
        yaw_rad: (N,) yaw of the contact frame about the plane normal [rad].
        attempt: (N,) the attempt index that produced each candidate (with the seed, chain and
            target, it reproduces it).
        target_plane: (T,) the plane each target lies on ("table" or a further plane's name,
            `planecal.models.BenchPlane`; its ``targets`` row is in that plane's frame), or
            None: every target is on the table (a table-only pool, whose file has no such
            array).
    """

    joint_names: np.ndarray
    q: np.ndarray
    base_pose: np.ndarray
    chain: np.ndarray
    target: np.ndarray
    targets: np.ndarray
    target_chain: np.ndarray
    contact_offset: np.ndarray
    plane: np.ndarray
    ik_residual: np.ndarray
    com_margin_m: np.ndarray
    clearance_m: np.ndarray
    yaw_rad: np.ndarray
    attempt: np.ndarray
    target_plane: np.ndarray | None = None

    def __post_init__(self):
        _validate(self, "pool")

    def __len__(self) -> int:
        return int(self.q.shape[0])

    @property
    def plane_names(self) -> tuple[str, ...]:
        """The planes the targets lie on, the table first, then in order of first use."""
        if self.target_plane is None:
            return (TABLE_PLANE,)
        names = dict.fromkeys([TABLE_PLANE, *self.target_plane.tolist()])
        return tuple(names)

    def row_planes(self) -> np.ndarray:
        """(N,) the plane each candidate touches ("table" throughout a table-only pool)."""
        if self.target_plane is None:
            return np.full(len(self), TABLE_PLANE, dtype=PLANE_DTYPE)
        return self.target_plane[self.target].astype(PLANE_DTYPE)

    def rows_of(self, side: str) -> np.ndarray:
        """Row indices of the candidates of one chain."""
        get_chain(side)
        return np.flatnonzero(self.chain == side)

    def chain_postures(self) -> dict[str, ChainPostures]:
        """Each chain's candidates in chain joint order (chains without candidates left out)."""
        col = {n: i for i, n in enumerate(self.joint_names.tolist())}
        out = {}
        for side in CHAIN_NAMES:
            rows = self.rows_of(side)
            if rows.size:
                cols = np.array([col[j] for j in get_chain(side).joints])
                out[side] = ChainPostures(self.q[np.ix_(rows, cols)], rows)
        return out

    def postures(self, path: Path | None = None) -> PoolPostures:
        """The selection's view: every candidate's chain posture (N, 15) and chain."""
        q_chain = np.zeros((len(self), 15))
        for cp in self.chain_postures().values():
            q_chain[cp.rows] = cp.q
        return PoolPostures(q_chain, np.asarray(self.chain).astype(str), path)


@dataclass(frozen=True)
class PoolPostures:
    """The selection's view of a pool: each candidate's chain posture and chain, one row each.

    Attributes:
        q_chain: (N, 15) joint angles [rad] of each candidate's chain, in chain order.
        sides: (N,) chain of each candidate.
        path: the file they came from (None when built in memory).
    """

    q_chain: np.ndarray
    sides: np.ndarray
    path: Path | None = None

    @property
    def n(self) -> int:
        """Number of candidates."""
        return len(self.sides)

    def rows(self, side: str) -> np.ndarray:
        """Pool indices of the candidates of one chain."""
        return np.flatnonzero(self.sides == side)


_PER_ROW = {
    "q": None,
    "base_pose": 7,
    "chain": 0,
    "target": 0,
    "contact_offset": 7,
    "ik_residual": 0,
    "com_margin_m": 0,
    "clearance_m": 0,
    "yaw_rad": 0,
    "attempt": 0,
}
KEYS = tuple(f.name for f in fields(Pool) if f.name != "target_plane")
"""The arrays every pool file holds."""
OPTIONAL_KEYS = ("target_plane",)
"""The arrays a pool file holds only when set (a pool on several planes)."""
PLANE_DTYPE = "U32"
"""Width of a plane name (`planecal.models.PLANE_NAME`: at most 32 characters)."""


def _validate(pool: Pool, where: str) -> None:
    names = pool.joint_names
    if names.ndim != 1 or names.dtype.kind != "U":
        raise DataError(
            f"{where}: joint_names must be a (J,) string array; got {names.dtype} {names.shape}"
        )
    n = pool.q.shape[0] if pool.q.ndim == 2 else -1
    for key, width in _PER_ROW.items():
        a = getattr(pool, key)
        want = (n, len(names)) if key == "q" else ((n,) if width == 0 else (n, width))
        if a.shape != want:
            raise DataError(f"{where}: {key} must have shape {want}; got {a.shape}")
    n_t = pool.targets.shape[0]
    for key, want in (("targets", (n_t, 2)), ("target_chain", (n_t,)), ("plane", (4,))):
        if getattr(pool, key).shape != want:
            raise DataError(
                f"{where}: {key} must have shape {want}; got {getattr(pool, key).shape}"
            )
    for key in ("chain", "target_chain"):
        bad = sorted(set(getattr(pool, key).tolist()) - set(CHAIN_NAMES))
        if bad:
            raise DataError(f"{where}: {key} holds {bad[0]!r}; valid: {', '.join(CHAIN_NAMES)}")
    if pool.target.dtype.kind not in "iu" or (
        n and (pool.target.min() < 0 or pool.target.max() >= n_t)
    ):
        raise DataError(f"{where}: target must be integer indices in [0, {n_t})")
    if n and np.any(pool.target_chain[pool.target] != pool.chain):
        raise DataError(f"{where}: a candidate's chain differs from its target's chain")
    if pool.target_plane is not None:
        tp = pool.target_plane
        if tp.shape != (n_t,) or tp.dtype.kind != "U":
            raise DataError(
                f"{where}: target_plane must be a ({n_t},) string array; got {tp.dtype} {tp.shape}"
            )
        bad = [v for v in tp.tolist() if not PLANE_NAME.fullmatch(v)]
        if bad:
            raise DataError(
                f"{where}: target_plane holds {bad[0]!r}; a plane name is a lower-case identifier"
            )
    for key in ("q", "base_pose", "contact_offset", "plane"):
        if not np.all(np.isfinite(getattr(pool, key))):
            raise DataError(f"{where}: {key} has non-finite values")


def save_pool(path: str | Path, pool: Pool) -> Path:
    """Write ``pool`` to ``path`` atomically."""
    with atomic_file(path) as f:
        np.savez(
            f,
            format_version=np.array(POOL_FORMAT_VERSION),
            **{k: getattr(pool, k) for k in KEYS},
            **{k: getattr(pool, k) for k in OPTIONAL_KEYS if getattr(pool, k) is not None},
        )
    return Path(path)


def load_pool(path: str | Path) -> Pool:
    """Read and validate a pool file (missing key, wrong shape -> DataError naming it)."""
    path = Path(path)
    if path.is_dir():
        raise DataError(f"pool file {path} is a directory; expected a pool .npz file")
    if not path.is_file():
        raise DataError(f"pool file {path} does not exist")
    try:
        with path.open("rb") as f:
            magic = f.read(4)
    except OSError as e:
        raise DataError(f"pool file {path} cannot be read: {e.strerror or e}") from None
    if magic != b"PK\x03\x04":
        raise DataError(
            f"pool file {path} is not an npz pool file (a zip of numpy "
            "arrays, as `planecal candidates` writes)"
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as e:
        raise DataError(
            f"pool file {path} is truncated or corrupt (not a readable npz without pickles: {e})"
        ) from None
    missing = [k for k in KEYS if k not in arrays]
    if missing:
        raise DataError(
            f"pool file {path} has no {missing[0]!r} array; a pool holds: " + ", ".join(KEYS)
        )
    version = int(arrays.get("format_version", POOL_FORMAT_VERSION))
    if version != POOL_FORMAT_VERSION:
        raise DataError(
            f"pool file {path} has format version {version}; this planecal "
            f"reads version {POOL_FORMAT_VERSION}"
        )
    try:
        return Pool(
            **{k: arrays[k] for k in KEYS}, **{k: arrays[k] for k in OPTIONAL_KEYS if k in arrays}
        )
    except PlanecalError as e:
        raise DataError(f"pool file {path}: {str(e).split(': ', 1)[1]}") from None
