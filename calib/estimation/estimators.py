"""The ways of estimating the parameters from few real contacts, under one interface.

Real logs hold 21 to 29 contacts per chain against 58 base parameters per chain, and those
contacts resolve only part of them. Each `Method` is one answer to that:

- ``plane``: only the table plane and the contact frame (the nominal robot; the baseline).
- ``offsets``: the plane, the contact frame and the 15 joint offsets (encoder zeros), the
  classic reduced model.
- ``lm``: least squares on the base parameters that the postures resolve (the paper's LM; with
  fewer equations than parameters it fits the noise).
- ``map``: all parameters, Gaussian prior from the error model (`planecal.calib.estimation.prior`),
the data weighed
  by a noise model: maximum a posteriori. The noise is either ``encoder`` (each joint reading
  with standard deviation ``noise_sigma`` [rad], propagated through the chain) or ``contact``
  (z [m], roll, pitch [rad] each with standard deviation ``noise_sigma``, the paper's metric in
  which 1 mm weighs as 1 mrad).

Every method estimates the plane and contact frame freely (flat prior for ``map``): the table and
the gripper of a real rig are not part of the robot's error model.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal, get_args

import numpy as np

from planecal.calib.estimation.identify import (
    CalibrationResult,
    build_identification_problem,
    solve,
)
from planecal.calib.estimation.prior import GaussianPrior, all_parameters
from planecal.calib.model.identifiability import (
    BaseParameters,
    base_parameters,
    random_contact_postures,
)
from planecal.calib.model.noise import NoiseModel, Weighting
from planecal.calib.model.plane_contact import PlaneContactModel, Postures
from planecal.core.errors import PlanecalError, check_choice
from planecal.models.geometric_errors import ErrorSigmas
from planecal.models.parameters import is_plane_parameter
from planecal.models.tree import rotation_parameter

MethodName = Literal["map", "lm", "offsets", "plane"]
METHOD_NAMES: tuple[str, ...] = get_args(MethodName)
NoiseKind = Literal["contact", "encoder"]
"""The noise that weighs the data against the prior in "map"."""
NOISE_KINDS: tuple[str, ...] = get_args(NoiseKind)
FLAT_PRIOR: tuple[str, ...] = ("*_plane.*", "*_contact.roll", "*_contact.pitch", "*.compliance")
"""Parameters of the rig, not of the robot: no prior (the contact height keeps one, since only
its sum with the plane height is observable); nor on an elastic model's compliances, which the
error model says nothing of."""


@dataclass(frozen=True)
class Method:
    """One estimator and its settings.

    Attributes:
        name: one of `METHOD_NAMES`.
        weighting: "gls" or "unweighted" (not for "map", which is GLS by definition).
        noise: "map" only: "contact" or "encoder", the noise that weighs data against prior.
        noise_sigma: "map" only: its standard deviation [m and rad for contact, rad for encoder].
        sigmas: "map" only: prior standard deviations of the robot's parameters.
        compliance_sigma: "map" only: prior standard deviation [rad/(N m)] of the joint
            groups' compliances (`planecal.calib.model.loaded`); inf (default) leaves them flat.
            The hip-flex compliances stay flat either way.
    """

    name: MethodName = "map"
    weighting: Weighting = "gls"
    noise: NoiseKind = "contact"
    noise_sigma: float = 0.002
    sigmas: ErrorSigmas = ErrorSigmas()
    compliance_sigma: float = float("inf")

    def __post_init__(self):
        check_choice("method", self.name, MethodName)
        check_choice("weighting", self.weighting, Weighting)
        if self.name == "map" and self.weighting != "gls":
            raise PlanecalError(
                "method 'map' weighs the data by their propagated encoder "
                "noise (gls); use weighting 'gls'"
            )
        check_choice("noise", self.noise, NoiseKind)
        if not (np.isfinite(self.noise_sigma) and self.noise_sigma > 0):
            raise PlanecalError(f"noise_sigma must be > 0; got {self.noise_sigma}")
        if not self.compliance_sigma > 0:
            raise PlanecalError(
                f"compliance_sigma must be > 0 (inf: flat); got {self.compliance_sigma}"
            )

    @property
    def label(self) -> str:
        """Name for reports and legends (with the noise level for "map")."""
        if self.name == "map":
            prior = ""
            if np.isfinite(self.compliance_sigma):
                prior = f", compliance prior {self.compliance_sigma:.3g} rad/(N m)"
            return f"map ({self.noise} noise {self.noise_text}{prior})"
        return self.name if self.weighting == "gls" else f"{self.name} ({self.weighting})"

    @property
    def noise_text(self) -> str:
        """The noise level as people read it: mm (and mrad) or deg."""
        if self.noise == "contact":
            return f"{1e3 * self.noise_sigma:g} mm"
        return f"{np.degrees(self.noise_sigma):g} deg"

    def noise_model(self) -> NoiseModel:
        """The noise model that weighs the data and scales the prior of "map"."""
        if self.noise == "encoder":
            return NoiseModel(encoder_sigma_rad=self.noise_sigma)
        return NoiseModel(contact_sigma=(self.noise_sigma,) * 3)

    def to_json_dict(self) -> dict:
        """Report entry: name, weighting, label (and for "map" its noise and prior)."""
        d: dict[str, object] = {"name": self.name, "weighting": self.weighting, "label": self.label}
        if self.name == "map":
            d.update(
                noise=self.noise,
                noise_sigma=self.noise_sigma,
                flat_prior=list(FLAT_PRIOR),
                prior_sigmas={
                    "translation_m": self.sigmas.translation_m,
                    "rotation_rad": self.sigmas.rotation_rad,
                    "contact_z_m": self.sigmas.contact_z_m,
                },
            )
            if np.isfinite(self.compliance_sigma):
                d["compliance_sigma_rad_per_nm"] = self.compliance_sigma
        return d


def manifold_regressor(
    model: PlaneContactModel, n_per_chain: int = 100, seed: int = 0
) -> np.ndarray:
    """Full regressor over random contact postures: what the plane can identify at all."""
    return model.evaluate(random_contact_postures(model, n_per_chain, seed)).jacobians()[0]


def estimate(
    method: Method, model: PlaneContactModel, postures: Postures, J_manifold: np.ndarray
) -> CalibrationResult:
    """Identify with ``method`` from ``postures``.

    Args:
        method: the estimator.
        model: nominal model (its planes are the starting guesses).
        postures: measured chain postures [rad], side -> (N, 15).
        J_manifold: `manifold_regressor` of ``model`` (or of a model with nearly the same
            planes), which fixes the identifiable parameter groups.
    """
    if method.name == "map":
        base = all_parameters(model.space)
        sigmas, flat = method.sigmas, FLAT_PRIOR
        if np.isfinite(method.compliance_sigma):  # the joint groups' compliances get a prior
            flat = (*(p for p in FLAT_PRIOR if p != "*.compliance"), "*_hip_flex_*.compliance")
            sigmas = replace(
                sigmas, overrides=(*sigmas.overrides, ("*.compliance", method.compliance_sigma))
            )
        prior = GaussianPrior.from_error_sigmas(base, sigmas, flat)
        return solve(
            build_identification_problem(model, postures, method.noise_model(), "gls", base, prior)
        )
    columns = _columns(method.name, model)
    base = resolved_base(model, postures, J_manifold, columns)
    return solve(build_identification_problem(model, postures, None, method.weighting, base))


def resolved_base(
    model: PlaneContactModel,
    postures: Postures,
    J_manifold: np.ndarray,
    columns: np.ndarray | None = None,
) -> BaseParameters:
    """Base parameters identifiable on the contact manifold that ``postures`` also resolve."""
    on_manifold = base_parameters(J_manifold, model.space, columns)
    J_data, _ = model.evaluate(postures).jacobians()
    return base_parameters(J_data, model.space, on_manifold.independent)


def _columns(name: str, model: PlaneContactModel) -> np.ndarray | None:
    names = model.space.names
    if name == "lm":
        return None
    keep = {n for n in names if is_plane_parameter(n)}
    if name == "offsets":
        for cm in model.chains.values():
            for j in cm.joint_names:
                keep.add(f"{j}.{rotation_parameter(cm.model, cm.model.getJointId(j))}")
    return np.array([i for i, n in enumerate(names) if n in keep])
