"""Names of the geometric parameters, and how chains share them.

Per chain: 6 per placement (``<urdf_joint>.px|py|pz|phix|phiy|phiz``) on the 17 placements of
`planecal.models.Chain.placements`, then 6 plane parameters: ``<side>_contact.z|roll|pitch``
(contact
frame in the flange) and ``<side>_plane.z|roll|pitch`` (table plane in the foot frame). That is
the paper's (N_J + 2) x 6 + 6 = 108. Two chains share the 12 torso placement parameters. A bench
with further planes (`planecal.models.BenchPlane`) gives each chain three more per plane,
``<side>_plane_<name>.z|roll|pitch`` (that plane in the foot frame), after the 108.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planecal.core.errors import InvalidName
from planecal.models import get_chain

PLACEMENT_COMPONENTS = ("px", "py", "pz", "phix", "phiy", "phiz")
PLANE_COMPONENTS = ("z", "roll", "pitch")
UNITS = {
    "px": "m",
    "py": "m",
    "pz": "m",
    "phix": "rad",
    "phiy": "rad",
    "phiz": "rad",
    "z": "m",
    "roll": "rad",
    "pitch": "rad",
    "compliance": "rad/(N m)",
}
"""Unit of each component; ``compliance`` is an elastic chain's (`planecal.calib.model.elastic`)."""


def chain_parameter_names(side: str) -> tuple[str, ...]:
    """The 108 parameter names of one chain, in the order of its theta vector."""
    chain = get_chain(side)
    names = [f"{j}.{c}" for j in chain.placements for c in PLACEMENT_COMPONENTS]
    names += [f"{chain.contact_prefix}.{c}" for c in PLANE_COMPONENTS]
    names += [f"{chain.plane_prefix}.{c}" for c in PLANE_COMPONENTS]
    return tuple(names)


def plane_prefix(side: str, plane: str) -> str:
    """Parameter prefix of plane ``plane`` in chain ``side``'s foot frame: ``<side>_plane`` for
    the table, ``<side>_plane_<name>`` for a further plane."""
    chain = get_chain(side)
    return chain.plane_prefix if plane == "table" else f"{chain.plane_prefix}_{plane}"


def plane_parameter_names(side: str, planes: Sequence[str]) -> tuple[str, ...]:
    """The 3 parameter names of each further plane (not the table) of chain ``side``, in order:
    the names a chain has after its 108 on a bench of several planes."""
    return tuple(
        f"{plane_prefix(side, p)}.{c}" for p in planes if p != "table" for c in PLANE_COMPONENTS
    )


_FURTHER_PLANE = re.compile(r"(left|right)_plane_[a-z][a-z0-9_]*")


def is_further_plane_prefix(prefix: str) -> bool:
    """True for ``<side>_plane_<name>``: a plane of the bench other than the table."""
    return _FURTHER_PLANE.fullmatch(prefix) is not None


def is_plane_parameter(name: str) -> bool:
    """True for the contact-frame and plane parameters (not joint placements)."""
    prefix = name.split(".")[0]
    return prefix.endswith(("_contact", "_plane")) or is_further_plane_prefix(prefix)


def unit_of(name: str) -> str:
    """'m' or 'rad'."""
    return UNITS[name.rsplit(".", 1)[1]]


@dataclass(frozen=True)
class ParameterSpace:
    """The parameter vector of one chain or several chains, with shared names counted once.

    Attributes:
        chains: chain sides in order.
        names: the parameter names, chain by chain, a shared one where it first appears.
        extra: per chain, names it has beyond its 108 geometric ones (an elastic chain's
            compliances), as (side, names) pairs; they follow that chain's geometric names.
    """

    chains: tuple[str, ...]
    names: tuple[str, ...]
    extra: tuple[tuple[str, tuple[str, ...]], ...] = ()

    @classmethod
    def for_chains(
        cls, chains: Sequence[str], extra: dict[str, Sequence[str]] | None = None
    ) -> ParameterSpace:
        """The space of ``chains`` (torso parameters shared) plus ``extra`` names per chain.

        Args:
            chains: chain sides, each once.
            extra: chain side -> parameter names after its geometric ones (compliances).
        """
        sides = tuple(chains)
        extras = {s: tuple(v) for s, v in (extra or {}).items() if v}
        if not sides:
            raise InvalidName("chain", "", ("left", "right"))
        if len(set(sides)) != len(sides):
            raise ValueError(f"chains repeated in {sides}")
        names: list[str] = []
        seen: set[str] = set()
        for side in sides:
            for n in chain_parameter_names(side) + extras.get(side, ()):
                if n not in seen:
                    seen.add(n)
                    names.append(n)
        return cls(sides, tuple(names), tuple((s, extras[s]) for s in sides if s in extras))

    @property
    def size(self) -> int:
        """Number N_p of parameters."""
        return len(self.names)

    def index(self, name: str) -> int:
        """Position of parameter ``name`` (InvalidName if it is not in the space)."""
        try:
            return self._index[name]
        except KeyError:
            raise InvalidName("parameter", name, self.names) from None

    def chain_columns(self, side: str) -> np.ndarray:
        """Indices into `names` of the 108 parameters of chain ``side`` (then its extra ones), in
        chain order."""
        if side not in self.chains:
            raise InvalidName("chain", side, self.chains)
        own = chain_parameter_names(side) + dict(self.extra).get(side, ())
        return np.array([self._index[n] for n in own])

    @property
    def _index(self) -> dict[str, int]:
        cache = self.__dict__.get("_index_cache")
        if cache is None:
            cache = {n: i for i, n in enumerate(self.names)}
            object.__setattr__(self, "_index_cache", cache)
        return cache
