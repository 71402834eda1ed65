"""Geometric errors as one value object that calib/ and sim/ both apply.

A `GeometricErrors` maps parameter names (`planecal.models.parameters`) to values [m or rad]; a
missing
name is zero. It is what the simulation injects into the "true" robot, what a calibration
estimates, and what `planecal.models.urdf` writes into URDFs.
"""

from __future__ import annotations

import fnmatch
import json
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from planecal.core.errors import InvalidName, PlanecalError
from planecal.models import CHAIN_NAMES
from planecal.models.parameters import (
    PLACEMENT_COMPONENTS,
    PLANE_COMPONENTS,
    ParameterSpace,
    chain_parameter_names,
    is_further_plane_prefix,
    unit_of,
)

ALL_NAMES = ParameterSpace.for_chains(CHAIN_NAMES).names


@dataclass(frozen=True)
class ErrorSigmas:
    """Standard deviations of the injected errors; defaults near the paper's identified
    magnitudes (translations +-6 mm, rotations up to 1.5 deg at 3 sigma).

    Attributes:
        translation_m: placement translations px, py, pz [m].
        rotation_rad: placement rotations phix, phiy, phiz [rad].
        contact_z_m, contact_tilt_rad: contact frame in the flange [m], [rad].
        plane_z_m, plane_tilt_rad: table plane [m], [rad].
        overrides: (glob pattern on parameter names, sigma) pairs applied last, in order.
        clip_sigmas: draws are clipped to +- this many sigmas.
    """

    translation_m: float = 0.002
    rotation_rad: float = float(np.deg2rad(0.5))
    contact_z_m: float = 0.002
    contact_tilt_rad: float = float(np.deg2rad(0.3))
    plane_z_m: float = 0.005
    plane_tilt_rad: float = float(np.deg2rad(0.5))
    overrides: tuple[tuple[str, float], ...] = ()
    clip_sigmas: float = 3.0

    def sigma(self, name: str) -> float:
        """Standard deviation [m or rad] of one parameter."""
        prefix, comp = name.rsplit(".", 1)
        if prefix.endswith("_contact"):
            s = self.contact_z_m if comp == "z" else self.contact_tilt_rad
        elif prefix.endswith("_plane") or is_further_plane_prefix(prefix):
            s = self.plane_z_m if comp == "z" else self.plane_tilt_rad
        else:
            s = self.translation_m if comp in ("px", "py", "pz") else self.rotation_rad
        for pattern, value in self.overrides:
            if fnmatch.fnmatchcase(name, pattern):
                s = value
        return float(s)


@dataclass(frozen=True)
class GeometricErrors:
    """Values [m or rad] of geometric error parameters; names not present are zero."""

    values: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        clean = {}
        for k, v in dict(self.values).items():
            if k not in _NAME_SET and not _further_plane_name(k):
                raise InvalidName("parameter", k, ALL_NAMES)
            v = float(v)
            if not np.isfinite(v):
                raise PlanecalError(f"error parameter {k} is not finite ({v})")
            if v != 0.0:
                clean[k] = v
        object.__setattr__(self, "values", types.MappingProxyType(clean))

    # ---- construction --------------------------------------------------------------------

    @classmethod
    def zero(cls) -> GeometricErrors:
        """No error: the nominal robot."""
        return cls({})

    @classmethod
    def from_vector(cls, space: ParameterSpace, x: np.ndarray) -> GeometricErrors:
        """Errors from a parameter vector ``x`` ordered as ``space.names``."""
        x = np.asarray(x, dtype=float).ravel()
        if x.shape != (space.size,):
            raise PlanecalError(f"parameter vector must have {space.size} values; got {x.shape}")
        return cls(dict(zip(space.names, x)))

    @classmethod
    def sample(
        cls,
        seed: int | np.random.Generator,
        sigmas: ErrorSigmas | None = None,
        chains: Sequence[str] = CHAIN_NAMES,
        shared_table: bool = True,
        planes: Sequence[str] = (),
    ) -> GeometricErrors:
        """Seeded Gaussian draw of every parameter of ``chains``, clipped at ``clip_sigmas``.

        With ``shared_table`` the plane errors of all chains are one draw: there is one physical
        table, and each chain's nominal plane frame is the same table frame seen from its foot.
        ``planes``: further planes of the bench (`planecal.models.BenchPlane` names); each one's
        z, roll and pitch are drawn after everything else (the table's draws stay the same), once
        for all chains, as the table's.
        """
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        sigmas = sigmas or ErrorSigmas()
        names = ParameterSpace.for_chains(chains).names
        vals = {}
        for n in names:
            s = sigmas.sigma(n)
            vals[n] = (
                float(np.clip(rng.normal(0.0, s), -sigmas.clip_sigmas * s, sigmas.clip_sigmas * s))
                if s > 0
                else 0.0
            )
        if shared_table:
            first = chains[0]
            for side in chains[1:]:
                for c in PLANE_COMPONENTS:
                    vals[f"{side}_plane.{c}"] = vals[f"{first}_plane.{c}"]
        for plane in planes:
            for c in PLANE_COMPONENTS:
                s = sigmas.sigma(f"{chains[0]}_plane_{plane}.{c}")
                v = float(
                    np.clip(rng.normal(0.0, s), -sigmas.clip_sigmas * s, sigmas.clip_sigmas * s)
                )
                for side in chains:
                    vals[f"{side}_plane_{plane}.{c}"] = v if s > 0 else 0.0
        return cls(vals)

    # ---- access --------------------------------------------------------------------------

    def get(self, name: str) -> float:
        """Error of parameter ``name`` [m or rad] (0 where not set)."""
        if name not in _NAME_SET and not _further_plane_name(name):
            raise InvalidName("parameter", name, ALL_NAMES)
        return self.values.get(name, 0.0)

    def placement(self, urdf_joint: str) -> np.ndarray:
        """(px, py, pz, phix, phiy, phiz) [m, rad] of one URDF joint origin."""
        return np.array([self.values.get(f"{urdf_joint}.{c}", 0.0) for c in PLACEMENT_COMPONENTS])

    def plane_terms(self, prefix: str) -> np.ndarray:
        """(z, roll, pitch) [m, rad] of ``<side>_contact`` or ``<side>_plane``."""
        return np.array([self.values.get(f"{prefix}.{c}", 0.0) for c in PLANE_COMPONENTS])

    def placement_joints(self) -> list[str]:
        """URDF joints with a non-zero placement error."""
        return sorted(
            {
                k.rsplit(".", 1)[0]
                for k in self.values
                if k.rsplit(".", 1)[1] in PLACEMENT_COMPONENTS
            }
        )

    def chain_theta(self, side: str) -> np.ndarray:
        """The 108-vector of chain ``side`` (`planecal.calib.model.kinematics.ChainModel` order)."""
        return np.array([self.values.get(n, 0.0) for n in chain_parameter_names(side)])

    def vector(self, space: ParameterSpace) -> np.ndarray:
        """The errors as a vector ordered as ``space.names`` (0 where not set)."""
        return np.array([self.values.get(n, 0.0) for n in space.names])

    def __add__(self, other: GeometricErrors) -> GeometricErrors:
        keys = set(self.values) | set(other.values)
        return GeometricErrors(
            {k: self.values.get(k, 0.0) + other.values.get(k, 0.0) for k in keys}
        )

    def __sub__(self, other: GeometricErrors) -> GeometricErrors:
        keys = set(self.values) | set(other.values)
        return GeometricErrors(
            {k: self.values.get(k, 0.0) - other.values.get(k, 0.0) for k in keys}
        )

    # ---- serialisation -------------------------------------------------------------------

    def to_json_dict(self) -> dict:
        """{name: {"value": v, "unit": "m"|"rad"}} for every non-zero parameter, sorted."""
        return {k: {"value": v, "unit": unit_of(k)} for k, v in sorted(self.values.items())}

    @classmethod
    def from_json_dict(cls, d: Mapping) -> GeometricErrors:
        """Inverse of `to_json_dict` (plain values or ``{"value": ...}`` entries)."""
        return cls({k: (v["value"] if isinstance(v, Mapping) else v) for k, v in d.items()})

    def dumps(self) -> str:
        """The errors as indented JSON text."""
        return json.dumps(self.to_json_dict(), indent=1)


_NAME_SET = frozenset(ALL_NAMES)


def _further_plane_name(name: str) -> bool:
    """``<side>_plane_<name>.z|roll|pitch``: a further plane's parameter (any plane name)."""
    prefix, _, comp = name.rpartition(".")
    return comp in PLANE_COMPONENTS and is_further_plane_prefix(prefix)
