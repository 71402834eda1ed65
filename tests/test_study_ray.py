"""Studies on real Ray: a fresh local instance, and a head this module starts on 127.0.0.1 with
token authentication on (Ray 2.61's default), ended by its process group's pid.

The campaign test (the MuJoCo campaign itself through Ray) runs a one-campaign study of
scenarios/quick.toml at the seed of the session's `quick` campaign (`quick_campaign`, built once
for the run's workers) and compares its row with that campaign's report: no standalone campaign
of its own. The study's copy of the scenario has another default seed and encoder noise, which
the study's seed and grid override back, so that both must reach the campaign; its recording is
off (the recording is written from the finished folder and changes no number). Engine tests
(cluster with token auth, several runs and seeds at once, error rows, resume, a node lost
mid-study on a three-node `ray.cluster_utils.Cluster`) use the synthetic round trip kind, a few
seconds a run.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from planecal.study import row_from_report

pytest.importorskip("ray", reason="the 'cluster' extra (Ray) is part of 'dev'")

QUICK = Path(__file__).parents[1] / "scenarios" / "quick.toml"
QUICK_SEED = 0
"""The seed of the session's `quick` campaign (the scenario's own)."""
SIGMA = 0.01
"""The scenario's encoder noise (the default): the study's grid sets it back to this."""
STUDY = f"""\
name = "quick_ray"
scenario = "quick_copy.toml"
seeds = [{QUICK_SEED}]
[grid]
"experiment.encoder_sigma_deg" = [{SIGMA}]
"""


def _quick_copy() -> str:
    """scenarios/quick.toml with another default seed (5) and encoder noise (0.05 deg), which
    the study overrides back, and no recording."""
    text = QUICK.read_text()
    for old, new in (
        (f"\nseed = {QUICK_SEED}\n\n[candidates]", "\nseed = 5\n\n[candidates]"),
        ("\n[recording]\n", "\n[recording]\nenabled = false\n"),
    ):
        assert text.count(old) == 1, f"scenarios/quick.toml changed: no {old!r}"
        text = text.replace(old, new)
    assert "[experiment]" not in text
    return text + "\n[experiment]\nencoder_sigma_deg = 0.05\n"


TIMING = ("total_s",)
"""Row columns that are wall-clock times: equal runs differ there and only there."""


def _short_tmp() -> Path:
    """A short folder under /tmp: Ray's Unix sockets live in its temp dir (108-byte limit)."""
    return Path(tempfile.mkdtemp(prefix="pcray", dir="/tmp"))


def _env(tmp: Path, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}  # never an outer cluster
    # Ray starts its workers at nice 15: beside other work (a loaded dev machine) the local
    # study's campaigns got 4.5 % of a core and its setup took 20 min; at 0 they share equally
    env.update(RAY_TMPDIR=str(tmp), OPENBLAS_NUM_THREADS="1", RAY_worker_niceness="0", **extra)
    return env


def _planecal(*args, env, timeout=1800) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "planecal.cli", *map(str, args)],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _rows(out: Path) -> dict[str, dict]:
    return {r["run_id"]: r for r in json.loads((out / "results.json").read_text())}


def _untimed(rows: dict[str, dict]) -> dict[str, dict]:
    return {k: {c: v for c, v in r.items() if c not in TIMING} for k, r in rows.items()}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_tmp():
    tmp = _short_tmp()
    yield tmp
    shutil.rmtree(tmp, ignore_errors=True)


@pytest.fixture(scope="module")
def local_study(tmp_path_factory, ray_tmp, request) -> tuple[Path, Path]:
    """The one-campaign study of `_quick_copy` on a fresh local Ray instance (2 CPUs), files
    collected, started before the session's `quick` campaign is asked for, so that the two run
    at the same time (one pool: the second waits for the cache entry): (study folder, the
    `quick` campaign's folder)."""
    d = tmp_path_factory.mktemp("campaign_study")
    (d / "quick_copy.toml").write_text(_quick_copy())
    (d / "study.toml").write_text(STUDY)
    out, err = d / "local", (d / "stderr").open("w")
    study = subprocess.Popen(
        [sys.executable, "-m", "planecal.cli", "study", str(d / "study.toml")]
        + ["--out", str(out), "--collect"],
        env=_env(ray_tmp),
        stdout=subprocess.DEVNULL,
        stderr=err,
    )
    try:
        quick = request.getfixturevalue("quick_campaign")
        assert study.wait(timeout=1800) == 0, (d / "stderr").read_text()[-3000:]
    finally:
        if study.poll() is None:
            study.kill()
            study.wait()
        err.close()
    return out, quick


def test_local_study_row_equals_the_quick_campaign(local_study):
    """Campaign test: the study's row (its task played the contacts on one process, the seed
    and the encoder noise from the study, not from its scenario) is the row of the session's
    `quick` campaign, played on two; the run's files are collected and the study's report
    counts it."""
    out, quick = local_study
    rows = _rows(out)
    run_id = f"encoder_sigma_deg={SIGMA}__seed={QUICK_SEED}"
    assert list(rows) == [run_id]
    rep = json.loads((quick / "report.json").read_text())
    assert rep["seed"] == QUICK_SEED and rep["run"]["workers"] == 2
    assert _untimed(rows) == _untimed(
        {run_id: row_from_report(run_id, rep, ["experiment.encoder_sigma_deg"])}
    )
    r = rows[run_id]
    assert r["status"] == "ok" and r["seed"] == QUICK_SEED
    assert r["experiment.encoder_sigma_deg"] == SIGMA
    # a campaign may fall short of k per chain (its attempts are capped): not the engine's
    assert 0 < r["contacts_succeeded"] <= r["contacts_attempted"] and r["dof"] == 114
    assert isinstance(r["covariance_consistent"], bool)  # the campaign's bootstrap ran
    run = out / "runs" / run_id
    assert (run / "report.md").is_file() and (run / "calibrated.urdf").is_file()  # collected
    ran = json.loads((run / "report.json").read_text())
    assert ran["run"]["workers"] == 1 and ran["seed"] == QUICK_SEED
    assert not (run / "recording.rrd").exists()  # the copy's recording is off
    md = (out / "report.md").read_text()
    assert "runs: 1; finished 1, raised 0, lost 0" in md


@pytest.fixture(scope="module")
def ray_head(ray_tmp):
    """``ray start --head --block`` on 127.0.0.1 with 2 CPUs, in its own process group and
    temp dir, with a token of its own (RAY_AUTH_TOKEN_PATH): (address, the client's env, the
    worker node's cache). The node has a planecal cache of its own, as a machine that shares
    no filesystem with the driver."""
    tmp = _short_tmp()
    token = tmp / "token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    port = _free_port()
    env = _env(ray_tmp, RAY_AUTH_TOKEN_PATH=str(token))
    node_cache = tmp / "node_cache"
    ports = {
        f"--{name}": _free_port()
        for name in (
            "dashboard-agent-listen-port",
            "dashboard-agent-grpc-port",
            "runtime-env-agent-port",
            "metrics-export-port",
            "node-manager-port",
            "object-manager-port",
        )
    }
    cmd = [
        str(Path(sys.executable).parent / "ray"),
        "start",
        "--head",
        "--port",
        str(port),
        "--node-ip-address",
        "127.0.0.1",
        "--num-cpus",
        "2",
        "--block",
        "--temp-dir",
        str(tmp / "ray"),
        "--include-dashboard",
        "false",
        "--object-store-memory",
        str(100 * 1024**2),
        "--disable-usage-stats",
        *(str(x) for kv in ports.items() for x in kv),
    ]
    log = (tmp / "head.log").open("w")
    head = subprocess.Popen(
        cmd,
        env={**env, "PLANECAL_CACHE": str(node_cache)},
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        deadline = time.time() + 90
        while True:  # the GCS port answers once the head is up
            assert head.poll() is None, (tmp / "head.log").read_text()[-3000:]
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.time() < deadline, "the Ray head did not come up in 90 s"
                time.sleep(0.5)
        yield f"127.0.0.1:{port}", env, node_cache
    finally:
        # the head's own group (gcs, raylet, workers), killed: after a study, SIGTERM's graceful
        # stop took 34 s of the suite (measured; 0.2 s killed, nothing of it left), and this
        # throwaway head's temp dir goes with it
        with contextlib.suppress(ProcessLookupError):
            os.killpg(head.pid, signal.SIGKILL)
        head.wait()
        log.close()
        shutil.rmtree(tmp, ignore_errors=True)


def test_cluster_study_with_token_auth_gives_the_same_rows(ray_head, tmp_path, ray_tmp):
    """Engine test (round trips, to keep the suite short; the campaign kind against a head was
    run by hand, with a worker killed mid-run): the same study against the head (joined with
    --address and the head's token) gives the rows of a fresh local Ray; the heavy files stay
    on the node's own cache without --collect; a wrong token is refused in one line. One cell
    cannot identify (1 training contact per chain for 114 base parameters): its rows say why,
    the other runs finish, the command exits 1."""
    address, env, node_cache = ray_head
    study = tmp_path / "rt.toml"
    study.write_text(ROUNDTRIP.format(seeds="[0, 1]", train="[1, 30]"))
    local = tmp_path / "local"
    p = _planecal("study", study, "--out", local, env=_env(ray_tmp, PLANECAL_CACHE=str(tmp_path)))
    assert p.returncode == 1, p.stderr[-3000:]
    out = tmp_path / "cluster"
    p = _planecal("study", study, "--out", out, "--address", address, env=env)
    assert p.returncode == 1, p.stderr[-3000:]
    # stderr is not a terminal: no bar, but a line per finished run (the last says 4 of 4)
    lines = [ln for ln in p.stderr.splitlines() if ln.startswith("study rt: ")]
    assert len(lines) == 4 and lines[-1].startswith("study rt: 4/4 runs, 2 failed; "), lines
    rows = _rows(out)
    assert _untimed(rows) == _untimed(_rows(local))
    assert list(rows) == [f"train={t}__seed={s}" for t in (1, 30) for s in (0, 1)]
    for seed in (0, 1):
        bad, good = rows[f"train=1__seed={seed}"], rows[f"train=30__seed={seed}"]
        assert bad["status"] == "error" and "need at least 38 postures" in bad["error"]
        assert bad["roundtrip.train"] == 1 and bad["nees"] is None
        assert good["status"] == "ok" and good["error"] == "" and good["dof"] == 114
        assert good["validation_calibrated_z_mm"] < good["validation_nominal_z_mm"]
        rec = json.loads((out / "runs" / good["run_id"] / "run.json").read_text())
        assert (out / "runs" / good["run_id"] / "report.json").is_file()
        assert Path(rec["worker"]["dir"]).is_relative_to(node_cache)
    labels = {"run_id": "", "seed": 0}
    a, b = (_untimed(rows)[f"train=30__seed={s}"] | labels for s in (0, 1))
    assert a != b  # two seeds, two answers (not only two labels)
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 5 and csv[0].endswith("roundtrip.train,error")
    assert "train=1__seed=0 | error | Unidentifiable" in (out / "report.md").read_text()
    (tmp_path / "wrong_token").write_text(secrets.token_hex(32))
    no_token = _env(ray_tmp, RAY_AUTH_TOKEN_PATH=str(tmp_path / "wrong_token"))
    p = _planecal(
        "study",
        study,
        "--out",
        tmp_path / "refused",
        "--address",
        address,
        env=no_token,
        timeout=120,
    )
    assert p.returncode == 2 and "RAY_AUTH_TOKEN_PATH" in p.stderr, p.stderr[-2000:]
    assert "Traceback" not in p.stderr


ROUNDTRIP = """\
name = "rt"
kind = "roundtrip"
seeds = {seeds}
[roundtrip]
train = 30
validation = 3
[grid]
"roundtrip.train" = {train}
"""


def test_resume_after_an_interrupted_study_runs_only_the_missing_runs(tmp_path, ray_tmp):
    """Engine test (round trips): interrupt (SIGINT) once the first run is written, resume:
    the finished run is kept as it was, the others run, the rows are complete."""
    study = tmp_path / "rt.toml"
    # 4 runs one at a time, so that most are still to run when the SIGINT lands
    study.write_text(ROUNDTRIP.format(seeds=str(list(range(4))), train="[30]"))
    out = tmp_path / "out"
    env = _env(ray_tmp, PLANECAL_CACHE=str(tmp_path))  # worker folders: the test's own
    cmd = [
        sys.executable,
        "-m",
        "planecal.cli",
        "study",
        str(study),
        "--out",
        str(out),
        "--max-parallel",
        "1",
        "--quiet",
    ]
    # SIGINT at its default in the study (Python then turns it into KeyboardInterrupt): a suite
    # launched in the background (`nohup pytest &`) ignores SIGINT, and the study inherited
    # that, ran to the end and exited 0 (three loaded suites of the dev machine)
    first = subprocess.Popen(
        cmd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 300
    while not (out / "results.json").is_file() or not _rows(out):
        assert first.poll() is None and time.time() < deadline, first.communicate()[1][-3000:]
        time.sleep(0.05)
    os.kill(first.pid, signal.SIGINT)
    _, err = first.communicate(timeout=120)
    with contextlib.suppress(ProcessLookupError):  # anything of its local Ray still there
        os.killpg(first.pid, signal.SIGKILL)
    assert first.returncode == 130, err[-3000:]
    done = _rows(out)
    assert 1 <= len(done) < 4
    before = {k: (out / "runs" / k / "run.json").read_text() for k in done}
    p = _planecal("study", study, "--out", out, env=env)
    assert p.returncode == 2 and "--resume" in p.stderr  # a second plain run does not clobber
    p = _planecal("study", study, "--out", out, "--resume", env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    rows = _rows(out)
    assert list(rows) == [f"train=30__seed={s}" for s in range(4)]
    assert all(r["status"] == "ok" for r in rows.values())
    for k, text in before.items():  # not rerun: the same record, byte for byte
        assert (out / "runs" / k / "run.json").read_text() == text
        assert rows[k] == done[k]
    for k in set(rows) - set(done):
        rec = json.loads((out / "runs" / k / "run.json").read_text())
        assert rec["finished_at"] > max(json.loads(t)["finished_at"] for t in before.values())


NODE_LOSS = """\
name = "loss"
kind = "roundtrip"
seeds = [0, 1, 2, 3]
[roundtrip]
train = 30
validation = 2
chains = ["left"]
"""
"""Four one-chain round trips (about 3 s of one core each, URDFs left on their node)."""


def _records(out: Path) -> dict[str, dict]:
    """The run.json of every finished run (each folder is renamed into place whole)."""
    return {
        p.parent.name: json.loads(p.read_text())
        for p in (out / "runs").glob("*/run.json")
        if not p.parent.name.startswith(".")
    }


def test_a_study_survives_a_lost_node(tmp_path, monkeypatch):
    """A real three-node Ray cluster (`ray.cluster_utils.Cluster`, token auth on: a head that
    runs no task and two one-CPU worker nodes, each with a planecal cache of its own, as
    machines that share no filesystem). Once a worker node has finished a run and started
    another, its raylet is killed (no drain). The study still exits 0 with every row ok: the run
    in flight was rerun on the other node (its run.json lists the lost attempt) and gives the
    row of the same round trip computed here; the runs that had finished on the dead node keep
    their rows and light files, and their run.json says their heavy files are lost; the others'
    heavy files are on their node as listed."""
    from ray.cluster_utils import Cluster

    from planecal.study import RoundtripConfig, run_roundtrip

    tmp = _short_tmp()
    token = tmp / "token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    for k, v in _env(tmp, RAY_AUTH_TOKEN_PATH=str(token)).items():
        monkeypatch.setenv(k, v)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    study = tmp_path / "loss.toml"
    study.write_text(NODE_LOSS)
    out = tmp_path / "out"
    cache = {i: tmp / f"node{i}" for i in range(3)}
    cluster = None
    proc = None
    try:
        cluster = Cluster(
            initialize_head=True,
            head_node_args={
                "num_cpus": 0,  # the driver's node: every run goes to a worker node
                "include_dashboard": False,
                "temp_dir": str(tmp / "ray"),
                "env_vars": {"PLANECAL_CACHE": str(cache[0])},
            },
        )
        workers = [
            cluster.add_node(num_cpus=1, env_vars={"PLANECAL_CACHE": str(cache[i])}) for i in (1, 2)
        ]
        node_cache = {n.node_id: cache[i] for i, n in zip((1, 2), workers)}
        err = (tmp_path / "stderr").open("w")
        proc = subprocess.Popen(
            [sys.executable, "-m", "planecal.cli", "study", str(study), "--out", str(out)]
            + ["--address", cluster.address],
            env={**os.environ, "PLANECAL_CACHE": str(tmp / "driver")},
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
        )
        victim, deadline = None, time.time() + 300
        while victim is None:
            assert proc.poll() is None, (tmp_path / "stderr").read_text()[-3000:]
            assert time.time() < deadline, "no worker node held a finished run and a started one"
            done = {k: r["worker"]["node_id"] for k, r in _records(out).items()}
            for node in workers:
                # computing: its folder is made when the task starts, report.json at its end
                computing = {
                    p.name
                    for p in node_cache[node.node_id].glob("study_runs/*/*")
                    if not (p / "report.json").exists()
                }
                finished_here = sorted(k for k, n in done.items() if n == node.node_id)
                in_flight = sorted(computing - set(done))
                if finished_here and in_flight:
                    victim = node
                    break
            time.sleep(0.05)
        cluster.remove_node(victim, allow_graceful=False)  # SIGKILL: its raylet and workers
        survivor = next(n.node_id for n in workers if n is not victim)
        stdout, _ = proc.communicate(timeout=300)
        err.close()
        stderr = (tmp_path / "stderr").read_text()
        assert proc.returncode == 0, stderr[-3000:]
        rows, recs = _rows(out), _records(out)
        assert list(rows) == [f"seed={s}" for s in range(4)]
        assert all(r["status"] == "ok" and r["dof"] == 58 for r in rows.values()), rows
        cfg = RoundtripConfig(train=30, validation=2, chains=("left",))
        for k in in_flight:  # rerun where it could be, with the numbers of an undisturbed run
            rec = recs[k]
            assert [a["status"] for a in rec["attempts"]] == ["lost"], rec["attempts"]
            assert rec["attempts"][0]["error"].startswith(("NodeDiedError", "WorkerCrashedError"))
            assert rec["worker"]["node_id"] == survivor
            assert f"run {k} lost its worker" in stderr
            here = row_from_report(k, run_roundtrip(cfg, rows[k]["seed"]), [])
            assert _untimed({k: rows[k]}) == _untimed({k: here})
        for k in finished_here:  # finished on the dead node: row and light files stand
            heavy = recs[k]["heavy_files"]
            assert heavy["state"] == "lost" and heavy["node_id"] == victim.node_id, heavy
            assert sorted(heavy["files"]) == ["calibrated.urdf", "truth.urdf"]
            assert recs[k]["attempts"] == [] and (out / "runs" / k / "report.json").is_file()
        assert f"Ray node {victim.node_id} died; the heavy files of {len(finished_here)}" in stderr
        for k in set(rows) - set(finished_here):  # their heavy files are on the surviving node
            heavy = recs[k]["heavy_files"]
            assert heavy["state"] == "on_node" and heavy["node_id"] == survivor, heavy
            assert Path(heavy["dir"]).is_relative_to(node_cache[survivor])
            sizes = {f: (Path(heavy["dir"]) / f).stat().st_size for f in heavy["files"]}
            assert sizes == heavy["files"] and len(sizes) == 2
        assert (
            f"heavy files lost with their node: {len(finished_here)} run"
            in (out / "report.md").read_text()
        )
        assert "4/4 runs finished, 0 failed" in stdout
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
        if cluster is not None:
            cluster.shutdown()
        shutil.rmtree(tmp, ignore_errors=True)
