"""The bench's further planes in the MuJoCo scene: each a board at the scenario's pose (with its
injected error), its face where the plane frame says; the table-only scene unchanged."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from planecal import models, sim
from planecal.models.geometric_errors import GeometricErrors
from planecal.models.lie import tilt_error
from planecal.scenario import load_scenario
from planecal.sim.world.scene import plane_body_name

THREE = Path(__file__).parents[1] / "scenarios" / "three_planes.toml"


def _body_pose(scene, name: str) -> np.ndarray:
    b = scene.data.body(name)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = b.xmat.reshape(3, 3), b.xpos
    return T


def test_scene_planes_stand_where_the_scenario_puts_them():
    """Nominal truth: each board's body frame is the scenario's plane frame (centre_m, rpy_deg),
    its face site at the centre, its box behind the face; the table and robot are as without
    planes (same geoms plus one per board)."""
    sc = load_scenario(THREE)
    planes = sc.bench.further_planes()
    scene = sim.build_scene(bench=sc.bench.bench(), planes=planes)
    plain = sim.build_scene(bench=sc.bench.bench(), planes=())
    mujoco.mj_forward(scene.model, scene.data)
    assert scene.model.ngeom == plain.model.ngeom + len(planes)
    for p in planes:
        T = _body_pose(scene, plane_body_name(p.name))
        assert np.allclose(T, p.plane_in_world(), atol=1e-12)
        assert np.allclose(T, scene.T_world_planes[p.name], atol=1e-12)
        assert np.allclose(T[:3, 3], p.center_m, atol=1e-12)
        assert np.allclose(scene.data.site(f"{plane_body_name(p.name)}_face").xpos, p.center_m)
        g = scene.model.geom(plane_body_name(p.name))
        assert np.allclose(g.size, [p.size_m[0] / 2, p.size_m[1] / 2, p.thickness_m / 2])
        centre = scene.data.geom(plane_body_name(p.name)).xpos
        # the box lies behind the face, half its thickness along -normal
        assert np.allclose(centre, T[:3, 3] - T[:3, 2] * p.thickness_m / 2, atol=1e-12)
    assert np.allclose(scene.T_world_plane, plain.T_world_plane)


def test_scene_planes_carry_their_injected_errors():
    """A truth drawn with the planes: each board sits at its nominal frame times its error
    (z, roll, pitch in its own frame), one board for both chains."""
    sc = load_scenario(THREE)
    planes = sc.bench.further_planes()
    truth = GeometricErrors.sample(3, planes=[p.name for p in planes])
    scene = sim.build_scene(truth, sc.bench.bench(), planes=planes)
    mujoco.mj_forward(scene.model, scene.data)
    for p in planes:
        terms = truth.plane_terms(f"left_plane_{p.name}")
        assert np.abs(terms).max() > 0
        assert np.array_equal(terms, truth.plane_terms(f"right_plane_{p.name}"))
        expected = p.plane_in_world() @ tilt_error(*terms)
        assert np.allclose(_body_pose(scene, plane_body_name(p.name)), expected, atol=1e-12)
        assert not np.allclose(expected, p.plane_in_world(), atol=1e-5)


def test_boards_collide_as_the_table_does():
    """Each board's geom has the table's contact settings, and table_collision = false turns
    both off (the position checks through the bench; kept visual, or the compiler drops them)."""
    plane = models.BenchPlane("front", (0.78, 0.0, 0.95), (0.0, -90.0, 0.0), (0.5, 1.0))
    for on in (True, False):
        options = sim.SceneConfig(table_collision=on, keep_visual=not on)
        scene = sim.build_scene(planes=(plane,), options=options)
        m, g = scene.model, scene.model.geom(plane_body_name("front")).id
        assert m.geom_contype[g] == m.geom_contype[scene.table_geom] == int(on)
        assert m.geom_conaffinity[g] == m.geom_conaffinity[scene.table_geom] == int(on)
        assert np.array_equal(m.geom_friction[g], m.geom_friction[scene.table_geom])
        assert np.array_equal(m.geom_solref[g], m.geom_solref[scene.table_geom])


def test_recording_draws_each_board_where_the_scene_has_it(tmp_path):
    """log_further_planes: each board's box in recording.rrd, read back, has the MuJoCo board's
    centre and orientation (true pose, injected error included) and its half sizes."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    from planecal.campaign.recording.rerun_log import Recording
    from planecal.campaign.recording.writer import log_further_planes

    sc = load_scenario(THREE)
    planes = sc.bench.further_planes()
    truth = GeometricErrors.sample(4, planes=[p.name for p in planes])
    scene = sim.build_scene(truth, sc.bench.bench(), planes=planes)
    mujoco.mj_forward(scene.model, scene.data)
    path = tmp_path / "r.rrd"
    rec = Recording(path, "planes")
    logged = log_further_planes(rec, planes, truth)
    rec.close()
    store = RrdReader(path).store()
    for p in planes:
        assert np.allclose(logged[p.name], scene.T_world_planes[p.name], atol=1e-12)
        chunks = store.stream().filter(content=f"/world/planes/{p.name}").to_chunks()
        tbl = pa.Table.from_batches([c.to_record_batch() for c in chunks])
        centre = np.array(tbl.column("Boxes3D:centers").to_pylist()[0][0])
        quat = np.array(tbl.column("Boxes3D:quaternions").to_pylist()[0][0])
        half = np.array(tbl.column("Boxes3D:half_sizes").to_pylist()[0][0])
        g = scene.data.geom(plane_body_name(p.name))
        assert np.allclose(centre, g.xpos, atol=1e-6)
        R = _rotation_xyzw(quat)
        assert np.allclose(R, g.xmat.reshape(3, 3), atol=1e-6)
        assert np.allclose(half, scene.model.geom(plane_body_name(p.name)).size, atol=1e-7)


def _rotation_xyzw(q) -> np.ndarray:
    x, y, z, w = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
