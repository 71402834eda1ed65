"""Validation plans: a posture planned with a chain model puts that model's contact frame on
its table, whatever model it is."""

from __future__ import annotations

import numpy as np

from planecal import sim
from planecal.calib import build_model
from planecal.campaign.tracking import PLAN_TOLERANCE, plan_with_chain
from planecal.sim.control.play import plan_goal


def test_a_plan_with_the_true_chain_puts_its_contact_frame_on_the_table(robot, truth):
    """Planned with the true chain (millimetres and degrees off the nominal one), each of 8
    postures reads z, roll and pitch within PLAN_TOLERANCE in that chain's model; the nominal
    posture it starts from reads millimetres there. One of them (right, the second target)
    needs the continuation steps: from the pool posture alone its IK cycles between two
    branches 9 um apart. Before (each solve from the previous, the first offset from the pool
    posture's reading, 0.1 um), 5 of the 15 failed validation postures of 15 campaigns were
    plans still 0.2-9 um off after their 8 steps."""
    chains = build_model(robot.scene.bench)
    for side, k in [(s, k) for s in ("left", "right") for k in range(4)]:
        robot.stand()
        target = sim.random_targets(robot.scene.bench, side, 4, 3)[k]
        q_nom = plan_goal(robot, side, target).q
        cm, theta = chains.chains[side], truth.chain_theta(side)
        y_nom = cm.measure(robot.planning.chain_vector(q_nom, side), theta)[0]
        assert abs(y_nom[0]) > 2e-4  # 100x the tolerance
        q, detail = plan_with_chain(robot, cm, side, q_nom, theta)
        assert detail == "ok", detail
        y = cm.measure(robot.planning.chain_vector(q, side), theta)[0]
        assert abs(y[0]) < PLAN_TOLERANCE[0] and np.abs(y[1:]).max() < PLAN_TOLERANCE[1]
        nominal = cm.measure(robot.planning.chain_vector(q, side))[0]
        assert abs(nominal[0]) > 2e-4  # the nominal model does not read it on its table
