"""The campaign's estimator: the paper's LM, and MAP with the error model's prior when LM does
not converge."""

from __future__ import annotations

import numpy as np
import pytest

from planecal import calib
from planecal.campaign.identification_stage import LM, MAP_FALLBACK, estimate

NOISE = calib.NoiseModel(encoder_sigma_rad=float(np.deg2rad(0.01)))


@pytest.fixture(scope="module")
def left_contacts(bench):
    model = calib.build_model(bench, ("left",))
    base = calib.analyse(model, seed=1)
    truth = calib.GeometricErrors.sample(3)
    q = calib.contact_postures(model.chains["left"], truth.chain_theta("left"), 40, seed=4)
    q = calib.encoder_readings(q, NOISE.encoder_sigma_rad, 0.0, seed=5)
    return model, base, {"left": q}


def test_a_converged_lm_is_the_estimate(left_contacts):
    model, base, post = left_contacts
    res, estimator = estimate(model, base, post, NOISE, "gls")
    plain = calib.solve(calib.build_identification_problem(model, post, NOISE, "gls", base))
    assert estimator == LM and res.converged
    np.testing.assert_array_equal(res.xb, plain.xb)


def test_an_lm_that_does_not_converge_is_replaced_by_the_map_estimate(left_contacts):
    model, base, post = left_contacts
    res, estimator = estimate(model, base, post, NOISE, "gls", max_iterations=2)
    assert estimator == MAP_FALLBACK
    prior = calib.GaussianPrior.from_error_sigmas(base, calib.ErrorSigmas())
    direct = calib.solve(calib.build_identification_problem(model, post, NOISE, "gls", base,
                                                            prior=prior), 2)
    np.testing.assert_array_equal(res.xb, direct.xb)
    lm = calib.solve(calib.build_identification_problem(model, post, NOISE, "gls", base), 2)
    assert not lm.converged
    # the prior adds information: the posterior variances are smaller than LM's
    assert np.trace(res.covariance) < np.trace(lm.covariance)


def test_without_a_known_noise_model_lm_stays_the_estimate(left_contacts):
    model, base, post = left_contacts
    res, estimator = estimate(model, base, post, NOISE, "unweighted", max_iterations=2)
    assert estimator == LM and not res.converged
