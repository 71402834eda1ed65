"""Plane-contact geometric calibration of TALOS: model, design, estimation, real logs.

Pure calibration mathematics: never imports MuJoCo nor `planecal.sim`. Subpackages: `model` (what
a contact measures, base parameters), `design` (which postures), `estimation` (GLS/MAP
identification), `logs` (real joint logs). May import: `planecal.models` and the basics
(`planecal.core.errors`, `planecal.core.atomic`, `planecal.core.blas`). The flat API below is
the public one.
"""

from planecal.calib.design.detmax import DetmaxResult, DetmaxRun, detmax
from planecal.calib.design.doptimal import DOptimalDesign, certificate, d_optimal_weights
from planecal.calib.design.information import (
    CandidateInformation,
    candidate_information,
    check_identifiable,
    missing_directions,
    o1,
    o1_from_logdet,
)
from planecal.calib.design.iroc import IrocSelection, iroc, o1_along
from planecal.calib.design.pool import ChainPostures, Pool, load_pool, save_pool
from planecal.calib.estimation.consistency import BootstrapNees, bootstrap_nees, nees_band
from planecal.calib.estimation.covariance import studentized_d2
from planecal.calib.estimation.estimators import Method, estimate
from planecal.calib.estimation.identify import (
    CalibrationResult,
    IdentificationProblem,
    build_identification_problem,
    solve,
)
from planecal.calib.estimation.prior import GaussianPrior
from planecal.calib.estimation.residuals import residual_stats
from planecal.calib.logs.crossval import CrossValidation, cross_validate, select_by_cv
from planecal.calib.logs.joint_log import JointLog, read_chain_postures, read_joint_log
from planecal.calib.logs.log_calibration import LogCalibration, calibrate
from planecal.calib.logs.plane_fit import PlaneFit, fit_plane
from planecal.calib.model.identifiability import (
    BaseParameters,
    analyse,
    base_parameters,
    random_contact_postures,
    random_plane_contacts,
    random_postures,
)
from planecal.calib.model.kinematics import ChainModel, Evaluation
from planecal.calib.model.noise import NoiseModel
from planecal.calib.model.plane_contact import PlaneContactModel, Stacked, build_model
from planecal.calib.model.plane_sets import (
    finite_difference_regressor,
    perfect_data_pose_floor,
    plane_set_report,
)
from planecal.calib.model.synthetic import contact_postures, encoder_readings
from planecal.models.geometric_errors import ErrorSigmas, GeometricErrors
from planecal.models.parameters import ParameterSpace, chain_parameter_names
from planecal.models.urdf import perturbed_urdf, write_urdf

__all__ = [
    "BaseParameters",
    "BootstrapNees",
    "CalibrationResult",
    "CandidateInformation",
    "ChainModel",
    "ChainPostures",
    "CrossValidation",
    "DOptimalDesign",
    "DetmaxResult",
    "DetmaxRun",
    "ErrorSigmas",
    "Evaluation",
    "GaussianPrior",
    "GeometricErrors",
    "IdentificationProblem",
    "IrocSelection",
    "JointLog",
    "LogCalibration",
    "Method",
    "NoiseModel",
    "ParameterSpace",
    "PlaneContactModel",
    "PlaneFit",
    "Pool",
    "Stacked",
    "analyse",
    "base_parameters",
    "bootstrap_nees",
    "build_identification_problem",
    "build_model",
    "calibrate",
    "candidate_information",
    "certificate",
    "chain_parameter_names",
    "check_identifiable",
    "contact_postures",
    "cross_validate",
    "d_optimal_weights",
    "detmax",
    "encoder_readings",
    "estimate",
    "finite_difference_regressor",
    "fit_plane",
    "iroc",
    "load_pool",
    "missing_directions",
    "nees_band",
    "o1",
    "o1_along",
    "o1_from_logdet",
    "perfect_data_pose_floor",
    "perturbed_urdf",
    "plane_set_report",
    "random_contact_postures",
    "random_plane_contacts",
    "random_postures",
    "read_chain_postures",
    "read_joint_log",
    "residual_stats",
    "save_pool",
    "select_by_cv",
    "solve",
    "studentized_d2",
    "write_urdf",
]
