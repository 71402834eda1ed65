"""The planecal command line: JSON outputs and clean failures (exit 2, one line, no traceback)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from planecal import models
from planecal.cli import main

QUICK = Path(__file__).parents[1] / "scenarios" / "quick.toml"


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "planecal.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_identifiability_json_reports_each_chain_and_combined(capsys):
    assert main(["identifiability", "--json", "--postures", "60"]) == 0
    rep = json.loads(capsys.readouterr().out)
    for label, n_params in (("left", 108), ("right", 108), ("combined", 204)):
        r = rep[label]
        assert r["n_params"] == n_params
        assert len(r["base_parameters"]) == r["n_base"]
        assert r["n_base_joints_only"] < r["n_base"]
        assert set(r["base_parameters"]).isdisjoint(r["not_identifiable"])
    assert rep["combined"]["n_base"] == 114 and rep["combined"]["n_base_joints_only"] == 110


def test_roundtrip_json_improves_held_out_error_and_writes_urdfs(capsys, tmp_path):
    assert (
        main(
            [
                "roundtrip",
                "--json",
                "--chains",
                "left",
                "--train",
                "30",
                "--validation",
                "5",
                "--seed",
                "3",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    v = d["validation"]
    assert v["after"]["rms"]["z_mm"] < 0.5 * v["before"]["rms"]["z_mm"]
    assert d["recovery"]["dof"] == d["n_base"] == 58
    saved = json.loads((tmp_path / "roundtrip.json").read_text())
    assert saved["recovery"] == d["recovery"]
    for name in ("nominal", "truth", "calibrated"):
        robot = models.load_pinocchio_model(tmp_path / f"{name}.urdf")
        assert robot.existFrame("left_contact")


@pytest.mark.parametrize(
    "args, message",
    [
        (["roundtrip", "--chains", "middle"], "invalid chain 'middle'; valid: left, right, both"),
        (["roundtrip", "--train", "0"], "expected a positive integer, got 0"),
        (
            ["roundtrip", "--chains", "left", "--train", "5"],
            "5 postures give 15 equations for 58 base parameters; need at least 20 postures",
        ),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
        (
            ["campaign", str(QUICK), "--out", "unused", "--workers", "0"],
            "argument --workers: expected a positive integer, got 0",
        ),
    ],
)
def test_bad_usage_exits_2_with_one_line_and_no_traceback(args, message):
    p = _run(*args)
    assert p.returncode == 2
    assert message in p.stderr
    assert "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") <= 2  # argparse adds its usage line


@pytest.mark.parametrize(
    "out, failure",
    [
        ("/proc/planecal-nowhere/run", "No such file or directory"),  # a folder that cannot be made
        ("{file}/run", "Not a directory"),  # a file where a folder goes
    ],
)
def test_os_errors_at_the_output_path_exit_2_naming_the_path(tmp_path, out, failure):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = out.format(file=blocker)
    p = _run("campaign", str(QUICK), "--out", out, "--quiet")
    assert p.returncode == 2, p.stderr[-2000:]
    line = p.stderr.strip()
    assert "\n" not in line and "Traceback" not in line
    assert line.startswith("planecal campaign: error: ") and failure in line
    assert str(Path(out).parent) in line or out in line


HEAVY = ("numpy", "scipy", "pinocchio", "mujoco", "casadi", "ray", "rerun", "pyarrow", "tqdm")
"""Packages a subcommand imports when it runs, never while the parser is built (scipy.stats
through `planecal.calib` cost every ``planecal`` command 1.5 CPU s before it parsed a word)."""

_LOADED = """\
import sys
from planecal.cli import main
for argv in {argvs!r}:
    try:
        main(argv)
    except SystemExit:
        pass
print(" ".join(sorted(sys.modules)))
"""


def test_help_and_usage_errors_import_nothing_heavy():
    """``planecal --help``, a subcommand's help and usage errors (each subcommand's parser built)
    load the CLI, its commands and `planecal.core.errors` only: no calibration, models or sim,
    none of HEAVY. A top-level import of any of them in a command module fails here."""
    argvs = [
        ["--help"],
        ["campaign", "--help"],
        ["identify", "--noise", "bogus"],
        ["select", "--bogus"],
        ["roundtrip", "--train", "0"],
    ]
    p = subprocess.run(
        [sys.executable, "-c", _LOADED.format(argvs=argvs)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert "usage: planecal" in p.stdout and "expected a positive integer, got 0" in p.stderr
    loaded = p.stdout.splitlines()[-1].split()
    heavy = sorted(m for m in loaded if m.split(".")[0] in HEAVY)
    assert heavy == [], f"building the CLI imported {heavy[:10]}"
    ours = {m for m in loaded if m.split(".")[0] == "planecal"}
    allowed = {"planecal", "planecal.cli", "planecal.commands", "planecal.core"}
    extra = sorted(
        m
        for m in ours - allowed
        if not m.startswith("planecal.commands.") and m != "planecal.core.errors"
    )
    assert extra == [], f"building the CLI imported {extra}"
    assert {f"planecal.commands.{c}" for c in ("campaign", "identify", "study")} <= ours
