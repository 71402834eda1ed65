"""Shared fixtures: models and a simulated scene (built once per session), the real TALOS logs,
log writers; every test that simulates checks that MuJoCo raised no warning."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the CLI (planecal.cli.main)

import csv  # noqa: E402
import shutil  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from planecal import (
    calib,  # noqa: E402
    models,  # noqa: E402
)
from planecal.commands._common import REAL_LOGS_ENV, reference_logs_dir  # noqa: E402
from planecal.models import get_chain  # noqa: E402

QUICK_SCENARIO = Path(__file__).parents[1] / "scenarios" / "quick.toml"

SHARED_SCOPES = dict.fromkeys(
    (
        "test_campaign.py",
        "test_campaign_recording.py",
        "test_recording_viewer.py",
        "test_report_md.py",
    ),
    "quick_campaign",
)
"""Test modules that read the session's `quick` campaign: one unit of work for pytest-xdist,
so that one worker builds the campaign (each worker has its own session fixtures)."""

HEAVY_FIRST = ("test_study_ray.py", "test_campaign.py", "test_candidate_pool.py")
"""Modules handed out first (a few minutes each on 2 cores): started last, they would be the
suite's tail while the other worker idles."""


def pytest_collection_modifyitems(config, items):
    """The heavy modules first (a stable sort: the order within a module is kept)."""
    rank = {SHARED_SCOPES.get(m, m): i for i, m in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda it: rank.get(SHARED_SCOPES.get(it.path.name, it.path.name), len(rank)))


try:
    from xdist.scheduler import LoadScopeScheduling
except ImportError:  # xdist not installed: run with `-o addopts=-ra` (no -n), one process
    LoadScopeScheduling = None

if LoadScopeScheduling is not None:

    class _ModuleScheduling(LoadScopeScheduling):
        """pytest-xdist work units of one test module each (its module fixtures are built
        once), the modules of SHARED_SCOPES together, in collection order."""

        def _split_scope(self, nodeid: str) -> str:
            module = nodeid.split("::", 1)[0]
            return SHARED_SCOPES.get(Path(module).name, module)

    def pytest_xdist_make_scheduler(config, log):
        config.option.loadscopereorder = False  # HEAVY_FIRST's order, not by test count
        return _ModuleScheduling(config, log)


TALOS_LOG_JOINTS = (
    [f"arm_left_{i}_joint" for i in range(1, 8)]
    + [f"arm_right_{i}_joint" for i in range(1, 8)]
    + ["gripper_left_joint", "gripper_right_joint", "head_1_joint", "head_2_joint"]
    + [f"leg_left_{i}_joint" for i in range(1, 7)]
    + [f"leg_right_{i}_joint" for i in range(1, 7)]
    + ["torso_1_joint", "torso_2_joint"]
)
"""Column order of the 32 joint angles in the real TALOS logs (their README)."""


@pytest.fixture(scope="session")
def bench() -> models.Bench:
    return models.Bench()


@pytest.fixture(scope="session")
def model(bench) -> calib.PlaneContactModel:
    """Nominal plane-contact model of both chains."""
    return calib.build_model(bench)


@pytest.fixture(scope="session")
def base(model) -> calib.BaseParameters:
    """Base parameters of both chains over random contact postures."""
    return calib.analyse(model, seed=0)


@pytest.fixture(scope="session")
def limits() -> dict:
    return models.joint_limits()


def random_chain_postures(side: str, n: int, seed: int, limits: dict) -> np.ndarray:
    """Uniform in-limit draws (n, 15) in chain order."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([limits[j] for j in models.get_chain(side).joints]).T
    return rng.uniform(lo, hi, size=(n, 15))


@pytest.fixture(scope="session")
def real_logs() -> Path:
    """Folder of the real logs; skips (the one allowed skip) when it is absent."""
    path = reference_logs_dir(must_exist=False)
    if not (path / "left_train.csv").is_file():
        pytest.skip(
            f"real TALOS logs absent: no {path}/left_train.csv (clone the project "
            f"beside ../shared, or set {REAL_LOGS_ENV})"
        )
    return path


def write_talos_log(
    path: Path,
    side: str,
    Q: np.ndarray,
    leading_header_pad: bool = False,
    spots: list[str] | None = None,
) -> Path:
    """Write chain postures ``Q`` (N, 15) as a TALOS log, with either header quirk."""
    chain = get_chain(side)
    names = list(TALOS_LOG_JOINTS)
    header = (
        [""] * 4 + ["joint_names"] + names
        if leading_header_pad
        else ["joint_names"] + names + [""] * 4
    )
    with path.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        for k, q in enumerate(Q):
            angles = dict.fromkeys(names, 0.0) | dict(zip(chain.joints, q))
            spot = spots[k] if spots else f"table/contact_{k % 36 + 1:02d}"
            w.writerow(
                ["gripper", f"talos/{side}_gripper", "handle", spot, "joint_states"]
                + [repr(float(angles[n])) for n in names]
            )
    return path


def recorded_column(
    path: Path, entity: str, column: str, index: str
) -> tuple[np.ndarray, np.ndarray]:
    """(index values, column values) of a recording's ``entity`` chunks that hold ``column``,
    sorted by the timeline ``index``."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    batches = [
        c.to_record_batch()
        for c in RrdReader(path).store().stream().filter(content=entity).to_chunks()
    ]
    batches = [b for b in batches if column in b.schema.names and index in b.schema.names]
    tbl = pa.Table.from_batches(batches).sort_by(index)
    idx = tbl.column(index).to_numpy()
    return idx, np.array([np.asarray(v) for v in tbl.column(column).to_pylist()])


TRUTH_SEED = 0
"""Seed of the injected errors the simulation tests use (the default of ``planecal``)."""


@pytest.fixture(scope="session")
def truth():
    from planecal.calib import GeometricErrors

    return GeometricErrors.sample(TRUTH_SEED)


@pytest.fixture(scope="session")
def scene(truth):
    from planecal import sim

    return sim.build_scene(truth)


@pytest.fixture(scope="session")
def robot(scene):
    from planecal import sim

    rb = sim.SimRobot(scene)
    rb.stand()
    return rb


def warnings_raised(scene) -> dict[str, int]:
    """MuJoCo warning name -> count, for the warnings that fired."""
    import mujoco

    return {
        mujoco.mjtWarning(i).name: w.number for i, w in enumerate(scene.data.warning) if w.number
    }


@pytest.fixture(autouse=True)
def _no_mujoco_warnings(request):
    """Fail a test that used the shared scene if MuJoCo warned during it."""
    yield
    if "scene" in request.fixturenames or "robot" in request.fixturenames:
        sc = request.getfixturevalue("scene")
        assert warnings_raised(sc) == {}, f"MuJoCo warnings: {warnings_raised(sc)}"


@pytest.fixture(scope="session")
def quick_campaign(tmp_path_factory):
    """A finished campaign of scenarios/quick.toml (run once per session, ~2 min): its folder.

    Its contacts and validation holds are played on two worker processes (the resume test
    replays some on one, in the test's process, and must find the same numbers). The candidate
    pool goes through the cache, as in real use; set PLANECAL_CACHE to keep it between sessions.
    """
    from planecal.campaign import run_campaign
    from planecal.core.atomic import exclusive_lock
    from planecal.scenario import load_scenario

    if os.environ.get("PYTEST_XDIST_WORKER") is None:  # one process: its own folder
        out = tmp_path_factory.mktemp("quick_campaign")
        run_campaign(load_scenario(QUICK_SCENARIO), out, workers=2)
        return out
    # Under xdist one build serves the run's workers: the quick unit (SHARED_SCOPES) or a module
    # outside it (tests/test_study_ray.py's campaign study, tests/test_faults.py's folder cases),
    # whichever asks first; the others wait for it instead of a second build. The folder lives in
    # the run's base temp, shared by its workers; tests only read it.
    root = tmp_path_factory.getbasetemp().parent
    out, done = root / "quick_campaign", root / "quick_campaign.done"
    with exclusive_lock(root / "quick_campaign.lock"):
        if not done.is_file():
            shutil.rmtree(out, ignore_errors=True)  # a build killed half-way
            run_campaign(load_scenario(QUICK_SCENARIO), out, workers=2)
            done.touch()
    return out


@pytest.fixture(scope="session")
def random_seed9_contacts(bench):
    """The 54 contacts `planecal campaign` recorded for a random design of scenarios/default.toml,
    seed 9 (tests/data): (geometric model, base parameters as the campaign remaps them, the
    identification's noise model, the contact records). Left row 285 rests a fingertip on the
    table's edge (declared 3-point, true tilt 2.66 deg); the design is weak (O1 0.47 / 0.58 of
    the bound at k = 27 / 27)."""
    import json

    doc = json.loads(
        (Path(__file__).parent / "data" / "edge_contact_default_random_seed9.json").read_text()
    )
    noise = calib.NoiseModel(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in doc["noise"].items()}
    )
    model = calib.build_model(bench)
    base = calib.analyse(model, seed=doc["seed"])
    sigma = calib.ErrorSigmas()
    base = base.with_prior_remap(np.array([sigma.sigma(n) for n in model.space.names]))
    return model, base, noise, doc["contacts"]
