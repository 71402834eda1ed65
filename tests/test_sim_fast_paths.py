"""The control loop's cheap helpers give the same answers as the general code they replace."""

from __future__ import annotations

import numpy as np
import pytest

from planecal.models import CHAIN_NAMES
from planecal.sim.planning.support import inward_normals, polygon_margin_m
from planecal.sim.vec import norm
from planecal.sim.world.scene import fingertip_name


def test_vec_norm_has_the_bits_of_numpy_norm():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        a = rng.normal(size=int(rng.integers(1, 8))) * 10.0 ** int(rng.integers(-9, 4))
        assert norm(a) == np.linalg.norm(a)
        assert norm(a[::2]) == np.linalg.norm(a[::2])  # strided views too


def test_inward_normals_are_unit_and_give_the_inscribed_margin():
    angles = np.linspace(0.0, 2 * np.pi, 7)[:-1] + 0.3  # CCW regular hexagon, circumradius 2
    hexagon = np.column_stack([np.cos(angles), np.sin(angles)]) * 2.0 + [0.5, -1.0]
    n = inward_normals(hexagon)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    centre = np.array([0.5, -1.0])
    inscribed = 2.0 * np.cos(np.pi / 6)
    assert np.allclose(np.sum((centre - hexagon) * n, axis=1), inscribed)  # towards the centre
    assert polygon_margin_m(hexagon, centre, n) == pytest.approx(inscribed, abs=1e-12)
    assert polygon_margin_m(hexagon, centre, n) == polygon_margin_m(hexagon, centre)
    assert polygon_margin_m(hexagon, centre + [3.0, 0.0]) < 0.0


def test_scene_geom_indices_name_the_fingertips_and_the_robot(scene):
    m = scene.model
    for side in CHAIN_NAMES:
        tips = scene.tip_of_geom[side]
        assert {m.geom(g).name: i for g, i in tips.items()} == {
            fingertip_name(side, i): i for i in range(3)
        }
    robot = {g for g in range(m.ngeom) if m.geom_bodyid[g] in scene.robot_bodies}
    assert scene.robot_geoms == robot
    assert scene.table_geom not in scene.robot_geoms
    assert all(g in robot for s in CHAIN_NAMES for g in scene.tip_of_geom[s])


def test_the_monitor_reads_a_contact_free_step_as_table_contacts_does(robot):
    """The monitor skips `table_contacts` when MuJoCo found no contact: what it keeps must be
    what the general reader says of that step, and shared arrays must be read-only."""
    from planecal.sim.config import ContactConfig
    from planecal.sim.control.monitor import Monitor
    from planecal.sim.world.ground_truth import table_contacts

    scene = robot.scene
    robot.stand()
    assert scene.data.ncon == 0  # the standing robot touches nothing (welded soles)
    m = Monitor(scene, "left", ContactConfig(), robot.support_polygon())
    for _ in range(2):
        m.sample_contacts()
    general = table_contacts(scene, "left")
    for kept, read in zip(m.contacts, general):
        if isinstance(read, np.ndarray):
            assert np.array_equal(kept, read) and kept.dtype == read.dtype
            assert not kept.flags.writeable
        else:
            assert kept == read
    assert m._samples == 2 and m._force_sum == 0.0
    m.check()
    assert m.period_force_n == 0.0


def test_the_physics_rate_is_measured_on_a_copy_of_the_state(robot):
    d = robot.scene.data
    before = (d.time, d.qpos.copy(), d.qvel.copy(), d.ctrl.copy())
    rate = robot.physics_rate(steps=50, repeats=2)
    assert 0.0 < rate < 1e7  # steps per CPU second
    assert d.time == before[0]
    for now, then in zip((d.qpos, d.qvel, d.ctrl), before[1:]):
        assert np.array_equal(now, then)
