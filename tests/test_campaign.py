"""The end-to-end campaign (scenarios/quick.toml): report.json, outputs, resume, bad input."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from planecal import models
from planecal.campaign import run_campaign
from planecal.scenario import load_scenario

QUICK = Path(__file__).parents[1] / "scenarios" / "quick.toml"
COMPARE = Path(__file__).parents[1] / "scripts" / "compare_reports.py"
REQUIRED = (
    "scenario",
    "seed",
    "versions",
    "identifiability",
    "selection",
    "experiment",
    "identification",
    "validation",
    "recovery",
    "plane_in_sole",
    "timings_s",
)
ZRP = ("z_mm", "roll_deg", "pitch_deg")


@pytest.fixture(scope="module")
def report(quick_campaign):
    return json.loads((quick_campaign / "report.json").read_text())


def test_report_has_every_required_section(report):
    assert set(REQUIRED) <= set(report)
    assert report["scenario"]["name"] == "quick" and report["seed"] == 0
    for label in ("left", "right", "combined"):
        assert report["identifiability"][label]["n_base"] > 0
    assert report["identifiability"]["combined"]["n_base"] == 114
    for side in ("left", "right"):
        s = report["selection"][side]
        assert 0 < s["efficiency"] <= 1 + 1e-9 and s["O1"] <= s["bound_O1"] * (1 + 1e-9)
        assert s["k"] >= -(-report["identifiability"][side]["n_base"] // 3)
    assert report["timings_s"]["total"] > 0


def test_report_puts_the_predicted_accuracy_next_to_the_achieved_one(report):
    for side in ("left", "right"):
        s = report["selection"][side]
        p = s["predicted"]["map"]
        assert p["mean_abs"]["z_mm"] >= p["floor_mean_abs"]["z_mm"] > 0
        assert s["detmax"]["iroc_over_detmax"] == pytest.approx(s["O1"] / s["detmax"]["best_O1"])
    pred = report["validation"]["predicted"]
    assert (
        pred["achieved"]["prediction_z_mm"]
        == report["validation"]["prediction"]["calibrated"]["z_mm"]
    )
    for name in ("selection", "played"):
        assert pred[name]["touch_z_mm"] >= pred["achieved"]["touch_floor_z_mm"]
        assert 0 < pred[f"{name}_over_achieved"]["prediction_z_mm"] < 10


def test_the_covariance_check_reads_the_iroc_design_consistent(quick_campaign, report):
    """The identification's bootstrap (no truth) finds the IROC design's covariance consistent,
    as its NEES against the truth is (the quick runs of seeds 0-4 read 1.05-1.08 x dof), and the
    report says so."""
    check = report["identification"]["covariance_check"]
    assert check["draws"] == len(check["nees"]) >= 6 and check["dof"] == report["recovery"]["dof"]
    assert check["consistent"] and check["above_tail"] <= 1
    assert 0.7 < check["median_over_dof"] < 1.4
    assert "Covariance check without the truth" in (quick_campaign / "report.md").read_text()


def test_experiment_counts_add_up(report):
    e = report["experiment"]
    assert e["attempted"] == e["succeeded"] + sum(e["failures"].values())
    assert e["succeeded"] >= report["identification"]["n_used"]
    # what the truth says of the declared contacts: the truly 3-point ones lie on the table,
    # and the false declarations (2 fingers and a pivot the F/T cannot tell apart) stay rare
    assert e["three_point_true_z_mm_max_abs"] < 0.5 and e["three_point_true_tilt_deg_max"] < 0.5
    assert e["declared_three_point_but_not"] <= 0.1 * e["succeeded"]


def test_the_experiment_plays_the_motions_the_pool_certified(report):
    """The experiment re-plans every selected candidate's motion with the pool's limits and
    gets the pool's certificate back (nothing left unplayed), and certified motions play: on
    this seed every contact (60 of 60 when measured; the bar leaves room for other machines'
    last bits). Before the certificate the same campaign played 60 of 103."""
    e = report["experiment"]
    assert e["not_played"] == 0
    assert e["true_three_point"] == e["succeeded"] - e["declared_three_point_but_not"]
    assert e["succeeded"] >= 0.9 * e["attempted"]
    assert sum(e["played_failures"].values()) == e["attempted"] - e["succeeded"]


def test_calibration_lowers_residuals_and_validation_errors(report):
    """Residual RMS falls; on the unseen postures all three models held, the calibrated model
    touches closer to the table than the nominal one (true errors measured in MuJoCo) and
    predicts its contact frame from the encoders far better."""
    i, v = report["identification"], report["validation"]
    for k in ZRP:
        assert i["after"][k] < 0.2 * i["before"][k]
    assert v["held_by_all"] > 0 and v["attempted"] >= v["held_by_all"]
    for label in ("nominal", "calibrated", "truth_floor"):
        assert v[label]["n"] == v["held_by_all"] == v["prediction"][label]["n"]
    assert v["calibrated"]["z_mm"] < 0.5 * v["nominal"]["z_mm"]
    assert v["prediction"]["calibrated"]["z_mm"] < 0.2 * v["prediction"]["nominal"]["z_mm"]
    assert report["recovery"]["dof"] == i["n_base"]


def _contact_in_plane(
    urdf: Path, side: str, plane_in_sole: np.ndarray, postures: np.ndarray
) -> np.ndarray:
    """(N, 3) z [mm], roll, pitch [deg] of ``<side>_contact`` in the plane frame, by Pinocchio
    alone from ``urdf`` at chain postures ``postures`` (chain order, foot -> hand)."""
    import pinocchio as pin

    robot = models.load_pinocchio_model(urdf)
    data = robot.createData()
    sole, contact = robot.getFrameId(f"{side}_sole_link"), robot.getFrameId(f"{side}_contact")
    idx = [robot.joints[robot.getJointId(j)].idx_q for j in models.get_chain(side).joints]
    out = []
    for q_chain in postures:
        q = pin.neutral(robot)
        q[idx] = q_chain
        pin.framesForwardKinematics(robot, data, q)
        T_sole_contact = (data.oMf[sole].inverse() * data.oMf[contact]).homogeneous
        T = np.linalg.solve(plane_in_sole, T_sole_contact)
        out.append(
            [
                1e3 * T[2, 3],
                np.degrees(np.arctan2(T[2, 1], T[2, 2])),
                np.degrees(-np.arcsin(T[2, 0])),
            ]
        )
    return np.array(out)


def test_urdfs_load_in_pinocchio_and_carry_the_contact_frames(quick_campaign, report):
    """calibrated.urdf puts <side>_contact where the report's identified plane model says: at
    the recorded encoders of the contacts the identification used, Pinocchio alone puts the
    calibrated URDF's contact frame on the identified table plane (report.json plane_in_sole)
    to the identification's own residual, where the nominal URDF on the nominal plane misses
    by the residual before calibration."""
    from planecal.campaign.folder import CampaignFolder

    folder = CampaignFolder(quick_campaign)
    used = folder.identification.used
    for name in ("nominal", "truth", "calibrated"):
        robot = models.load_pinocchio_model(quick_campaign / f"{name}.urdf")
        for side in ("left", "right"):
            assert robot.existFrame(f"{side}_contact")
    rms = {}
    for label, urdf in (("identified", "calibrated"), ("nominal", "nominal")):
        errors = []
        for side in ("left", "right"):
            T = np.array(report["plane_in_sole"][side][label])
            assert T.shape == (4, 4) and np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3))
            Q = np.array([folder.contact(s, r).q_encoders for s, r in used if s == side])
            errors.append(_contact_in_plane(quick_campaign / f"{urdf}.urdf", side, T, Q))
        rms[label] = np.sqrt(np.mean(np.vstack(errors) ** 2, axis=0))
    after, before = report["identification"]["after"], report["identification"]["before"]
    for k, key in enumerate(ZRP):
        assert rms["identified"][k] == pytest.approx(after[key], rel=1e-4)
        assert rms["nominal"][k] == pytest.approx(before[key], rel=1e-4)


def test_the_elastic_model_on_a_rigid_robot_falls_back_to_the_geometric_fit(
    quick_campaign, tmp_path
):
    """`quick` is rigid. Identified again from the same contacts with ``model = "elastic"``,
    the four hip compliances are consistent with zero (|c| / std < 3, Wald statistic below
    the chi2(4) 1 % threshold), so the estimate is the geometric model's, bit for bit, and the
    validation that follows plans with it (no compliance)."""
    from planecal.campaign.stages import StageContext, identification
    from planecal.core.errors import PlanecalError
    from planecal.scenario import with_overrides

    work = tmp_path / "elastic"
    shutil.copytree(quick_campaign, work)
    sc = with_overrides(load_scenario(QUICK), {"identification.model": "elastic"})
    with pytest.raises(PlanecalError, match=r"scenario 'quick' with another \[identification\]"):
        run_campaign(sc, work, resume=True, workers=1)  # campaign.json: not the same campaign
    ctx = StageContext.of(sc, work, 0, workers=1)  # its stages, run by hand
    for stage in ("truth", "experiment"):  # reused: the same inputs
        assert ctx.folder.finished(stage, ctx.keys[stage]) is not None, stage
    assert ctx.folder.finished("identification", ctx.keys["identification"]) is None
    result = identification.run(ctx)
    fit = result.fit
    test = fit.compliance_test
    assert test.dof == 4 and not test.kept and test.statistic < test.threshold
    assert fit.model == "geometric" and fit.compliance_rad_per_nm == {}
    assert all(abs(a["compliance_over_std"]) < 3 for a in fit.compliance.values())
    geometric = json.loads((quick_campaign / "stages" / "identification.json").read_text())
    assert [p.value for p in fit.base_parameters] == [
        p["value"] for p in geometric["result"]["result"]["base_parameters"]
    ]
    assert not (work / "compliance.json").exists()
    assert identification.belief_compliance(sc, ctx.bench, result) is None


def test_contacts_were_played_on_two_worker_processes(quick_campaign):
    """Each process played a share of the session campaign (not this one, not just one)."""
    pids = Counter(
        json.loads(p.read_text())["worker_pid"]
        for p in (quick_campaign / "contacts").glob("*.json")
    )
    assert len(pids) == 2 and os.getpid() not in pids and min(pids.values()) >= 10


def _numbers(d):
    """The report section without wall-clock timings."""
    if isinstance(d, dict):
        return {
            k: _numbers(v)
            for k, v in d.items()
            if "seconds" not in k and "wall" not in k and k != "this_run"
        }
    if isinstance(d, list):
        return [_numbers(v) for v in d]
    return d


@pytest.mark.parametrize(
    "body, message",
    [
        (
            "[selection]\nk_rule = 'best'\n",
            "k_rule must be one of predicted, full_pool, global, paper",
        ),
        ("[truth]\nscale = 'x'\n", "scale must be a number in [0.0, 10.0]"),
    ],
)
def test_a_bad_scenario_exits_2_naming_file_and_key(tmp_path, body, message):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "planecal.cli",
            "campaign",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2
    assert message in p.stderr and str(path) in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "out").exists()


def _session_processes(sid: int) -> list[int]:
    """Pids of the live processes of session ``sid`` (what a command started, workers too)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # ended meanwhile
            continue
        if int(fields[3]) == sid and fields[0] != "Z":  # the session id, not a zombie
            pids.append(int(stat.parent.name))
    return pids


def _campaign_cli(work: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "planecal.cli", "campaign", str(QUICK), "--out", str(work)]
        + ["--resume", "--workers", "2", "--quiet", *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own session: every process it starts is found by sid
    )


def test_sigterm_ends_the_campaign_and_a_resume_on_one_worker_gives_the_numbers_of_two(
    quick_campaign, tmp_path
):
    """The session campaign played its contacts and holds on two processes. Delete every fourth
    contact and validation posture (both chains' first) and every stage after the selection,
    then resume on two workers (the CLI) and send SIGTERM to the main process mid-contacts: it
    ends as Ctrl-C does, exit 143, one line, no process left. Resume again with one worker (in
    this process, each contact after others than before): every section of the report has the
    session campaign's numbers, bit for bit (scripts/compare_reports.py's comparison), and only
    the deleted records were played again. (One test, one replay: the terminated run and the
    one-worker resume were two tests that each replayed a share of the campaign.)"""
    work = tmp_path / "resumed"
    shutil.copytree(quick_campaign, work)
    lost = []
    for sub in ("contacts", "validation"):
        for p in sorted((work / sub).glob("*.json"))[::4]:
            lost.append(p.relative_to(work))
            p.unlink()
            p.with_suffix(".npz").unlink(missing_ok=True)
    kept = {
        p.relative_to(work): p.read_bytes()
        for sub in ("contacts", "validation")
        for p in (work / sub).glob("*.json")
    }
    for stage in ("experiment", "identification", "validation"):
        (work / "stages" / f"{stage}.json").unlink()
    (work / "report.json").unlink()
    before = len(list((work / "contacts").glob("*.json")))
    proc = _campaign_cli(work)
    deadline = time.monotonic() + 600
    while (
        len(list((work / "contacts").glob("*.json"))) <= before
        and proc.poll() is None
        and time.monotonic() < deadline
    ):
        time.sleep(0.2)  # until the workers have played a contact: mid-experiment
    assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert err == "planecal campaign: terminated (resumable with --resume)\n"
    deadline = time.monotonic() + 30
    while _session_processes(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _session_processes(proc.pid) == []  # the workers and the resource tracker ended
    assert not (work / "report.json").exists()
    assert len(list((work / "contacts").glob("*.json"))) < before + sum(
        rel.parts[0] == "contacts" for rel in lost
    )  # terminated with contacts still to play
    rep = run_campaign(load_scenario(QUICK), work, resume=True, workers=1)
    first = json.loads((quick_campaign / "report.json").read_text())
    assert first["run"]["workers"] == 2 and rep["run"]["workers"] == 1
    same = subprocess.run(
        [
            sys.executable,
            str(COMPARE),
            str(quick_campaign / "report.json"),
            str(work / "report.json"),
        ],
        capture_output=True,
        text=True,
    )
    assert same.returncode == 0, same.stdout[-3000:]
    for key in ("selection", "experiment", "identification", "validation", "recovery"):
        assert _numbers(rep[key]) == _numbers(first[key]), key
    assert all((work / rel).read_bytes() == data for rel, data in kept.items())  # reused
    assert all((work / rel).is_file() for rel in lost)  # played again
    assert {rel.name.split("_")[0] for rel in lost if rel.parts[0] == "validation"} == {
        "left",
        "right",
    }


def test_no_campaign_module_imports_mujoco_into_calib(tmp_path):
    """calib/ stays pure: importing it never imports MuJoCo."""
    code = "import planecal.calib, sys; print('mujoco' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path
    )  # not the repository root: the installed package
    assert out.stdout.strip() == "False"


def test_a_finished_campaign_gathers_into_the_study_it_belongs_to(quick_campaign, report, tmp_path):
    """planecal.study.gather_campaigns (scripts/study_from_campaigns.py): the campaign's row is
    the one its report gives, under the study's run id; a folder whose seed or scenario matches
    no run of the study is refused."""
    from planecal.core.errors import PlanecalError
    from planecal.study import gather_campaigns
    from planecal.study.rows import row_from_report

    study = tmp_path / "s.toml"
    study.write_text(f'scenario = "{QUICK}"\nseeds = [0, 1]\n')
    rows, missing = gather_campaigns(study, tmp_path / "out", [quick_campaign])
    assert rows == [row_from_report("seed=0", report, [])] and missing == ["seed=1"]
    assert json.loads((tmp_path / "out" / "results.json").read_text()) == rows
    assert "runs: 1; finished 1" in (tmp_path / "out" / "report.md").read_text()
    study.write_text(f'scenario = "{QUICK}"\nseeds = [1]\n')
    with pytest.raises(PlanecalError, match="matches no run"):
        gather_campaigns(study, tmp_path / "out2", [quick_campaign])
    study.write_text(
        f'scenario = "{QUICK}"\nseeds = [0]\n[grid]\n"experiment.encoder_sigma_deg" = [0.02]\n'
    )
    with pytest.raises(PlanecalError, match="matches no run"):
        gather_campaigns(study, tmp_path / "out3", [quick_campaign])
