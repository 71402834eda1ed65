"""Fault suite (issue 26, part A): the CLI refuses bad input cleanly.

Every case runs ``python -m planecal.cli`` in a fresh folder on one bad input and checks that it
exits 2 with ONE stderr line that names what is wrong (the option or the file) and what would be
valid, no traceback, and that nothing new or half-written is left on disk: neither in the
folder it ran in nor beside its inputs. Each case fails at argument checking or file reading.
"""

from __future__ import annotations

import errno
import io
import json
import os
import random
import shutil
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import pytest
from conftest import write_talos_log

from planecal.calib import ErrorSigmas, GeometricErrors, contact_postures
from planecal.calib.design.synthetic_pool import synthetic_pool, write_pool
from planecal.calib.model.kinematics import ChainModel
from planecal.models import Bench

QUICK = Path(__file__).parents[1] / "scenarios" / "quick.toml"
STUDY = sorted((Path(__file__).parents[1] / "studies").glob("*.toml"))[0]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """The inputs every case may name: good and bad pools, logs, scenarios, folders."""
    d = tmp_path_factory.mktemp("inputs")
    pool = write_pool(d / "pool.npz", synthetic_pool(40, seed=1))
    (d / "truncated.npz").write_bytes(pool.read_bytes()[:1000])
    (d / "notes.txt").write_text("not a pool\n")
    (d / "adir").mkdir()
    (d / "existing").mkdir()
    (d / "a_file").write_text("")
    (d / "seed_neg.toml").write_text('name = "neg"\nseed = -3\n')
    (d / "seed_big.toml").write_text(f'name = "big"\nseed = {2**32}\n')
    bench = Bench()
    truth = GeometricErrors.sample(11, ErrorSigmas(), ("left",))
    chain = ChainModel("left", bench.plane_in_foot("left"), bench.contact_in_tool("left"))
    Q = contact_postures(chain, truth.chain_theta("left"), 30, seed=5)  # real contacts
    write_talos_log(d / "left.csv", "left", Q)
    _edit_log(
        write_talos_log(d / "arm10.csv", "left", Q, leading_header_pad=True),
        lambda r, cells: cells.__setitem__(5, "10.0") if r > 0 else None,
    )
    _edit_log(
        write_talos_log(d / "cell1e9.csv", "left", Q),
        lambda r, cells: cells.__setitem__(7, "1e9") if r == 7 else None,
    )
    _edit_log(
        write_talos_log(d / "unnamed.csv", "left", Q, leading_header_pad=True),
        lambda r, cells: cells.append("0.25") if r > 0 else None,
    )
    _campaign_folders(d)
    return d


def _campaign_folders(d: Path) -> None:
    """Folders a campaign may be pointed at: a user's, a campaign's (campaign.json of quick,
    seed 0), one of an older planecal (no campaign.json), campaign.json damaged in four ways."""
    from planecal.campaign.identity import identity
    from planecal.campaign.workdir import WorkDir
    from planecal.scenario import load_scenario

    (d / "user_files").mkdir()
    (d / "user_files" / "notes.txt").write_text("my notes\n")
    quick = identity(load_scenario(QUICK), 0)
    for name, ident in (
        ("campaign_q0", quick),
        ("campaign_torn", quick),
        ("campaign_noise", quick),
        ("campaign_edited", quick),
        ("campaign_newer", dict(quick, format=quick["format"] + 1, planecal="99.0")),
    ):
        WorkDir(d / name).write_record("campaign.json", ident)
    data = (d / "campaign_torn" / "campaign.json").read_bytes()
    (d / "campaign_torn" / "campaign.json").write_bytes(data[:20])
    (d / "campaign_noise" / "campaign.json").write_bytes(random.Random(0).randbytes(300))
    edited = d / "campaign_edited" / "campaign.json"
    edited.write_text(edited.read_text().replace('"seed": 0', '"seed": 3'))
    (d / "old_campaign" / "stages").mkdir(parents=True)
    (d / "old_campaign" / "stages" / "truth.json").write_text('{"key": "0", "result": {}}\n')
    (d / "old_campaign" / "report.json").write_text("{}\n")
    (d / "default.toml").write_text((QUICK.parent / "default.toml").read_text())
    (d / "quick_val4.toml").write_text(
        QUICK.read_text().replace("postures_per_chain = 3", "postures_per_chain = 4")
    )


def _edit_log(path: Path, fn) -> Path:
    lines = path.read_text().splitlines()
    out = []
    for r, line in enumerate(lines):
        cells = line.split(",")
        fn(r, cells)
        out.append(",".join(cells))
    path.write_text("\n".join(out) + "\n")
    return path


def _listing(*roots: Path) -> dict[str, int]:
    """Every path under ``roots`` with its size (folders: -1)."""
    out = {}
    for root in roots:
        for dirpath, dirnames, filenames in os.walk(root):
            for n in dirnames:
                out[os.path.join(dirpath, n)] = -1
            for n in filenames:
                p = os.path.join(dirpath, n)
                out[p] = os.path.getsize(p)
    return out


def _env(cwd: Path, env_extra: dict | None = None) -> dict:
    return dict(
        os.environ,
        PLANECAL_CACHE=str(cwd / ".." / "faults-cache"),
        COLUMNS="200",
        **(env_extra or {}),
    )


def _run(argv: list[str], cwd: Path, env_extra: dict | None = None, code: str | None = None):
    env = _env(cwd, env_extra)
    cmd = (
        [sys.executable, "-c", code, *argv]
        if code
        else [sys.executable, "-m", "planecal.cli", *argv]
    )
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


_FORK_SERVER = textwrap.dedent("""
    import json, os, signal, sys, traceback
    from planecal.cli import build_parser, main
    build_parser()
    # what the subcommands import when they run (the parser imports none of it), once, before
    # the forks: the scenario, the campaign and the study (calib, models, sim), replay, the logs
    import planecal.calib.logs.identify_logs, planecal.campaign, planecal.replay.run
    import planecal.study, planecal.sim.candidates, planecal.calib.design.selection
    for line in sys.stdin:
        req = json.loads(line)
        pid = os.fork()
        if pid == 0:  # the child: one `planecal ARGV` in its folder, with its environment
            signal.alarm(300)
            try:
                os.chdir(req["cwd"])
                os.environ.clear()
                os.environ.update(req["env"])
                os.dup2(os.open(os.devnull, os.O_RDONLY), 0)  # not the requests' pipe
                for fd, name in ((1, "stdout"), (2, "stderr")):
                    os.dup2(os.open(req[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC), fd)
                sys.argv = ["planecal", *req["argv"]]
                code = main(req["argv"])
            except SystemExit as e:  # argparse's usage errors, as `sys.exit(main())` exits
                code = e.code if isinstance(e.code, int) or e.code is None else 1
                if not isinstance(e.code, int) and e.code is not None:
                    print(e.code, file=sys.stderr)
            except BaseException:  # what the interpreter prints for an uncaught one
                traceback.print_exc()
                code = 1
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code or 0)
        _, status = os.waitpid(pid, 0)
        print(os.waitstatus_to_exitcode(status), flush=True)
""")
"""One process that imports the CLI once and forks a fresh child per case, which runs
``planecal.cli.main`` as ``python -m planecal.cli`` would (its own folder, environment, stdout,
stderr and exit status): the ~1.5 s of imports per case, 60-odd times, was most of this module's
time."""


@pytest.fixture(scope="module")
def cli(tmp_path_factory):
    """``run(argv, cwd)`` -> CompletedProcess of ``planecal ARGV`` in a child of the fork
    server, its outputs kept outside ``cwd``."""
    logs = tmp_path_factory.mktemp("cli_outputs")
    server = subprocess.Popen(
        [sys.executable, "-c", _FORK_SERVER],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    calls = []

    def run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
        calls.append(argv)
        out, err = logs / f"{len(calls)}.out", logs / f"{len(calls)}.err"
        req = {"argv": argv, "cwd": str(cwd), "env": _env(cwd), "stdout": str(out)}
        server.stdin.write(json.dumps(req | {"stderr": str(err)}) + "\n")
        server.stdin.flush()
        code = server.stdout.readline()
        assert code, "the fork server ended"
        return subprocess.CompletedProcess(argv, int(code), out.read_text(), err.read_text())

    yield run
    server.stdin.close()
    assert server.wait(timeout=60) == 0


# (id, argv with {in} for the inputs folder, {q} for scenarios/quick.toml and {study} for a study
# of studies/, what stderr says)
CASES = [
    # 1. seeds: one seed type for every subcommand, the scenario's seed checked
    (
        "campaign-seed-neg",
        ["campaign", "{q}", "--out", "x", "--seed", "-1"],
        ["planecal campaign: error: argument --seed", "[0, 2**32)", "-1"],
    ),
    (
        "campaign-seed-2**32",
        ["campaign", "{q}", "--out", "x", "--seed", str(2**32)],
        ["argument --seed", "[0, 2**32)"],
    ),
    (
        "campaign-scenario-seed-neg",
        ["campaign", "{in}/seed_neg.toml", "--out", "x"],
        ["seed_neg.toml: seed must be an integer in [0, 2**32); got -3"],
    ),
    (
        "candidates-scenario-seed-big",
        ["candidates", "{in}/seed_big.toml", "--out", "x"],
        ["seed_big.toml: seed must be an integer in [0, 2**32)"],
    ),
    ("roundtrip-seed-neg", ["roundtrip", "--seed", "-1"], ["roundtrip: error: argument --seed"]),
    (
        "identifiability-seed-neg",
        ["identifiability", "--seed", "-1"],
        ["identifiability: error: argument --seed", "[0, 2**32)"],
    ),
    ("contacts-seed-neg", ["contacts", "--seed", "-1"], ["contacts: error: argument --seed"]),
    (
        "contacts-error-seed-neg",
        ["contacts", "--error-seed", "-1"],
        ["contacts: error: argument --error-seed", "[0, 2**32)"],
    ),
    (
        "select-seed-neg",
        ["select", "{in}/pool.npz", "--seed", "-1"],
        ["select: error: argument --seed", "[0, 2**32)"],
    ),
    (
        "select-seed-text",
        ["select", "{in}/pool.npz", "--seed", "abc"],
        ["argument --seed", "'abc'"],
    ),
    # 3. pool files that are not pools
    (
        "select-truncated-npz",
        ["select", "{in}/truncated.npz"],
        ["truncated.npz is truncated or corrupt"],
    ),
    ("select-text-file", ["select", "{in}/notes.txt"], ["notes.txt is not an npz pool file"]),
    ("select-directory", ["select", "{in}/adir"], ["adir' is a directory"]),
    ("select-missing", ["select", "{in}/nope.npz"], ["nope.npz' does not exist"]),
    # 8. impossible joint angles
    (
        "identify-arm-10-rad",
        ["identify", "--chains", "left", "--train", "{in}/arm10.csv", "--out", "cal.urdf"],
        ["arm10.csv: row 2, column 6 (arm_left_1_joint): 10 rad is outside the joint's limits"],
    ),
    (
        "identify-cell-1e9",
        [
            "identify",
            "--chains",
            "left",
            "--train",
            "{in}/left.csv",
            "--validate",
            "{in}/cell1e9.csv",
            "--out",
            "cal.urdf",
        ],
        ["cell1e9.csv: row 8, column 8 (arm_left_3_joint): 1e+09 rad is outside"],
    ),
    # 9. a data cell no header cell names
    (
        "identify-unnamed-cell",
        ["identify", "--chains", "left", "--train", "{in}/unnamed.csv", "--out", "cal.urdf"],
        ["unnamed.csv: row 2 has 38 cells but the header (row 1) has 37"],
    ),
    # 10. output paths checked before any work
    (
        "identify-out-existing-dir",
        ["identify", "--chains", "left", "--train", "{in}/left.csv", "--out", "{in}/existing"],
        ["argument --out", "existing' is a directory; expected a file path"],
    ),
    (
        "identify-out-empty",
        ["identify", "--chains", "left", "--train", "{in}/left.csv", "--out", ""],
        ["argument --out: expected a file path, got an empty"],
    ),
    (
        "identify-out-under-file",
        [
            "identify",
            "--chains",
            "left",
            "--train",
            "{in}/left.csv",
            "--out",
            "{in}/a_file/cal.urdf",
        ],
        ["argument --out", "a_file' is a file (Not a directory)"],
    ),
    (
        "identify-no-out",
        ["identify", "--chains", "left", "--train", "{in}/left.csv"],
        ["the following arguments are required: --out"],
    ),
    (
        "select-save-info-existing-dir",
        ["select", "{in}/pool.npz", "--save-info", "{in}/existing"],
        ["argument --save-info", "existing' is a directory"],
    ),
    (
        "select-save-info-empty",
        ["select", "{in}/pool.npz", "--save-info", ""],
        ["argument --save-info: expected a file path, got an empty string"],
    ),
    (
        "select-figures-file",
        ["select", "{in}/pool.npz", "--figures", "{in}/a_file"],
        ["argument --figures", "a_file' is a file (Not a directory)"],
    ),
    (
        "roundtrip-out-empty",
        ["roundtrip", "--out", ""],
        ["argument --out: expected a folder path, got an empty string"],
    ),
    (
        "roundtrip-out-file",
        ["roundtrip", "--out", "{in}/a_file"],
        ["argument --out", "a_file' is a file (Not a directory)"],
    ),
    (
        "roundtrip-out-under-file",
        ["roundtrip", "--out", "{in}/a_file/run"],
        ["argument --out", "a_file' is a file (Not a directory)"],
    ),
    (
        "campaign-out-empty",
        ["campaign", "{q}", "--out", ""],
        ["campaign: error: argument --out: expected a folder path"],
    ),
    (
        "campaign-out-under-file",
        ["campaign", "{q}", "--out", "{in}/a_file/run"],
        ["argument --out", "is a file (Not a directory)"],
    ),
    (
        "contacts-out-file",
        ["contacts", "--out", "{in}/a_file"],
        ["contacts: error: argument --out", "Not a directory"],
    ),
    (
        "candidates-out-file",
        ["candidates", "{q}", "--out", "{in}/a_file"],
        ["candidates: error: argument --out", "Not a directory"],
    ),
    # 11. smaller gaps
    (
        "roundtrip-noise-1e9",
        ["roundtrip", "--noise-deg", "1e9"],
        ["argument --noise-deg", "a number in [0, 5] deg"],
    ),
    (
        "roundtrip-noise-nan",
        ["roundtrip", "--noise-deg", "nan"],
        ["argument --noise-deg", "in [0, 5] deg"],
    ),
    (
        "identify-cv-folds-1",
        [
            "identify",
            "--chains",
            "left",
            "--train",
            "{in}/left.csv",
            "--out",
            "cal.urdf",
            "--cv-folds",
            "1",
        ],
        ["argument --cv-folds: expected an integer >= 2"],
    ),
    (
        "identify-table-height-nan",
        [
            "identify",
            "--chains",
            "left",
            "--train",
            "{in}/left.csv",
            "--out",
            "cal.urdf",
            "--table-height",
            "nan",
        ],
        ["argument --table-height: expected a finite number, got nan"],
    ),
    (
        "identify-train-directory",
        ["identify", "--chains", "left", "--train", "{in}/adir", "--out", "cal.urdf"],
        ["argument --train: log file", "adir' is a directory"],
    ),
    (
        "identifiability-postures-1",
        ["identifiability", "--postures", "1"],
        ["argument --postures: expected an integer >= 20"],
    ),
    (
        "campaign-scenario-directory",
        ["campaign", "{in}/adir", "--out", "x"],
        ["scenario file", "adir' is a directory"],
    ),
    (
        "candidates-scenario-missing",
        ["candidates", "{in}/nope.toml", "--out", "x"],
        ["scenario file", "nope.toml' does not exist"],
    ),
    (
        "study-directory",
        ["study", "{in}/adir", "--out", "x"],
        ["study: error: argument STUDY.toml: study file", "adir' is a directory"],
    ),
    (
        "campaign-unknown-option",
        ["campaign", "{q}", "--out", "x", "--frobnicate"],
        ["planecal campaign: error: unrecognized arguments: --frobnicate"],
    ),
    (
        "select-unknown-option",
        ["select", "{in}/pool.npz", "--bogus", "1"],
        ["planecal select: error: unrecognized arguments: --bogus 1"],
    ),
    (
        "select-restarts-neg",
        ["select", "{in}/pool.npz", "--restarts", "-1"],
        ["argument --restarts: expected an integer >= 0, got -1"],
    ),
    (
        "identify-contact-depth-inf",
        [
            "identify",
            "--chains",
            "left",
            "--train",
            "{in}/left.csv",
            "--out",
            "cal.urdf",
            "--contact-depth",
            "inf",
        ],
        ["argument --contact-depth: expected a finite number, got inf"],
    ),
    (
        "study-out-file",
        ["study", "{study}", "--out", "{in}/a_file"],
        ["study: error: argument --out", "a_file' is a file (Not a directory)"],
    ),
    (
        "roundtrip-seed-2**32",
        ["roundtrip", "--seed", str(2**32)],
        ["argument --seed", "[0, 2**32)", str(2**32)],
    ),
    (
        "contacts-chain-middle",
        ["contacts", "--chain", "middle"],
        ["argument --chains/--chain: invalid choice: 'middle'"],
    ),
    (
        "identify-chains-middle",
        ["identify", "--chain", "middle", "--train", "{in}/left.csv", "--out", "cal.urdf"],
        ["argument --chains/--chain: invalid chain 'middle'; valid: left, right, both"],
    ),
    # 5, 6: what a campaign folder holds (campaign.json): nothing unlinked, nothing mixed
    (
        "campaign-new-into-a-users-folder",
        ["campaign", "{q}", "--out", "{in}/user_files"],
        ["--out", "user_files is not empty (it holds notes.txt)", "choose another --out"],
    ),
    (
        "campaign-new-into-a-campaign",
        ["campaign", "{q}", "--out", "{in}/campaign_q0"],
        ["is not empty (it holds the campaign of scenario 'quick', seed 0; pass --resume"],
    ),
    (
        "campaign-resume-not-a-campaign",
        ["campaign", "{q}", "--out", "{in}/user_files", "--resume"],
        ["--resume:", "user_files is not a campaign folder (no campaign.json; it holds notes"],
    ),
    (
        "campaign-resume-older-folder",
        ["campaign", "{q}", "--out", "{in}/old_campaign", "--resume"],
        ["old_campaign holds a campaign written before campaign.json", "a new folder"],
    ),
    (
        "campaign-resume-other-seed",
        ["campaign", "{q}", "--out", "{in}/campaign_q0", "--resume", "--seed", "3"],
        ["campaign_q0 holds the campaign of seed 0, not 3", "resume it with --seed 0"],
    ),
    (
        "campaign-resume-other-scenario",
        ["campaign", "{in}/default.toml", "--out", "{in}/campaign_q0", "--resume"],
        ["holds the campaign of scenario 'quick', not 'default' (campaign.json", "quick.toml"],
    ),
    (
        "campaign-resume-other-table",
        ["campaign", "{in}/quick_val4.toml", "--out", "{in}/campaign_q0", "--resume"],
        ["holds the campaign of scenario 'quick' with another [validation] (campaign.json"],
    ),
    (
        "campaign-resume-campaign-json-truncated",
        ["campaign", "{q}", "--out", "{in}/campaign_torn", "--resume"],
        ["campaign_torn/campaign.json is corrupt (not valid JSON, truncated or damaged"],
    ),
    (
        "campaign-resume-campaign-json-random-bytes",
        ["campaign", "{q}", "--out", "{in}/campaign_noise", "--resume"],
        ["campaign_noise/campaign.json is corrupt (not UTF-8 text", "put it back"],
    ),
    (
        "campaign-resume-campaign-json-edited",
        ["campaign", "{q}", "--out", "{in}/campaign_edited", "--resume", "--seed", "3"],
        ["campaign.json is corrupt (its content does not match its sha256"],
    ),
    (
        "campaign-resume-campaign-json-newer",
        ["campaign", "{q}", "--out", "{in}/campaign_newer", "--resume"],
        ["campaign_newer is a campaign folder of format 2 (planecal 99.0); this planecal reads"],
    ),
    # planecal replay: the real logs' designs on the virtual robot
    (
        "replay-seed-neg",
        [
            "replay",
            "--chain",
            "left",
            "--train",
            "{in}/left.csv",
            "--validate",
            "{in}/left.csv",
            "--scenario",
            "{q}",
            "--out",
            "x",
            "--seeds",
            "-1",
        ],
        ["argument --seeds: expected an integer >= 0, got -1"],
    ),
    (
        "replay-chain-middle",
        [
            "replay",
            "--chain",
            "middle",
            "--train",
            "{in}/left.csv",
            "--validate",
            "{in}/left.csv",
            "--scenario",
            "{q}",
            "--out",
            "x",
        ],
        ["argument --chain: invalid choice: 'middle'"],
    ),
    (
        "replay-missing-log",
        [
            "replay",
            "--chain",
            "left",
            "--train",
            "{in}/nope.csv",
            "--validate",
            "{in}/left.csv",
            "--scenario",
            "{q}",
            "--out",
            "x",
        ],
        ["nope.csv: no such file"],
    ),
    (
        "replay-effort-scale-0",
        [
            "replay",
            "--chain",
            "left",
            "--train",
            "{in}/left.csv",
            "--validate",
            "{in}/left.csv",
            "--scenario",
            "{q}",
            "--out",
            "x",
            "--effort-scale",
            "0",
        ],
        ["--effort-scale must be in [1, 10]; got 0.0"],
    ),
    (
        "replay-out-file",
        [
            "replay",
            "--chain",
            "left",
            "--train",
            "{in}/left.csv",
            "--validate",
            "{in}/left.csv",
            "--scenario",
            "{q}",
            "--out",
            "{in}/a_file",
        ],
        ["a_file exists and is not a directory"],
    ),
]


@pytest.mark.parametrize("argv, expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_exits_2_with_one_line_and_leaves_nothing(inputs, cli, tmp_path, argv, expected):
    argv = [
        a.replace("{in}", str(inputs)).replace("{q}", str(QUICK)).replace("{study}", str(STUDY))
        for a in argv
    ]
    before = _listing(tmp_path, inputs)
    p = cli(argv, tmp_path)
    err = p.stderr
    assert p.returncode == 2, (p.returncode, err[-3000:])
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith(f"planecal {argv[0]}: error: "), err
    for text in expected:
        assert text in err, err
    assert _listing(tmp_path, inputs) == before


def test_the_catalogue_covers_every_subcommand():
    from planecal.cli import SUBCOMMANDS

    assert {c[1][0] for c in CASES} == set(SUBCOMMANDS)
    assert len(CASES) >= 59


_FULL_DISK = textwrap.dedent("""
    import errno, os, sys
    real = os.fdopen
    class Full:
        def __init__(self, f): self.f = f
        def write(self, data): raise OSError(errno.ENOSPC, "No space left on device")
        def __enter__(self): return self
        def __exit__(self, *a): self.f.close()
        def __getattr__(self, k): return getattr(self.f, k)
    os.fdopen = lambda fd, *a, **k: Full(real(fd, *a, **k))
    from planecal.cli import main
    sys.exit(main(sys.argv[1:]))
""")
"""Runs the CLI with every atomic write failing as on a full disk."""


def test_full_disk_in_roundtrip_names_the_file_and_leaves_nothing(tmp_path):
    """No nominal.urdf and truth.urdf without roundtrip.json: the four files or none."""
    before = _listing(tmp_path)
    p = _run(
        ["roundtrip", "--chains", "left", "--train", "30", "--validation", "3", "--out", "run"],
        tmp_path,
        code=_FULL_DISK,
    )
    assert p.returncode == 2, p.stderr[-3000:]
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "cannot write run/" in p.stderr and "No space left on device" in p.stderr
    assert ".tmp" not in p.stderr and ".staged" not in p.stderr
    assert _listing(tmp_path) == before


def test_full_disk_in_identify_names_the_urdf_and_leaves_nothing(inputs, tmp_path):
    before = _listing(tmp_path)
    p = _run(
        [
            "identify",
            "--chains",
            "left",
            "--train",
            str(inputs / "left.csv"),
            "--method",
            "offsets",
            "--out",
            "cal.urdf",
            "--quiet",
        ],
        tmp_path,
        code=_FULL_DISK,
    )
    assert p.returncode == 2, p.stderr[-3000:]
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert p.stderr.startswith("planecal identify: error: cannot write cal.urdf: No space left")
    assert _listing(tmp_path) == before


def test_both_chain_spellings_are_one_option_everywhere(inputs, tmp_path):
    from planecal.cli import build_parser

    parser = build_parser()
    for cmd, extra in (
        ("roundtrip", []),
        ("select", [str(inputs / "pool.npz")]),
        ("identify", ["--train", str(inputs / "left.csv"), "--out", str(tmp_path / "c.urdf")]),
    ):
        for spelling in ("--chain", "--chains"):
            assert parser.parse_args([cmd, *extra, spelling, "left"]).chains == ("left",)
    for spelling in ("--chain", "--chains"):
        assert parser.parse_args(["contacts", spelling, "right"]).chain == "right"


def test_every_subcommand_has_quiet_and_every_seed_has_help():
    from planecal.cli import build_parser

    parser = build_parser()
    for name, sub in parser.get_default("subparsers").items():
        options = {s: a for a in sub._actions for s in a.option_strings}
        assert "--quiet" in options, name
        for opt in ("--seed", "--error-seed"):
            if opt in options:
                assert options[opt].help and "2**32" in options[opt].help, (name, opt)


class _Stderr(io.StringIO):
    def __init__(self, tty: bool):
        super().__init__()
        self.tty = tty

    def isatty(self) -> bool:
        return self.tty


@pytest.mark.parametrize("tty, quiet", [(False, False), (True, False), (False, True)])
def test_progress_is_lines_off_a_terminal_bars_on_one_and_nothing_when_quiet(
    monkeypatch, tty, quiet
):
    """Off a terminal: a line as each stage's progress opens, one per tick of a bar without a
    total, one per 10 % of one with a total (23 ticks: 3, 6, ..., 21, 23), and the notes; on a
    terminal tqdm's bars only (no such line); ``--quiet``: nothing at all."""
    from planecal.commands._common import progress_bars

    err = _Stderr(tty)
    monkeypatch.setattr(sys, "stderr", err)
    with progress_bars(quiet, lambda stage, total: "posture", "planecal campaign") as progress:
        progress.note("stage 1/7 truth ...")
        progress("candidates", None)("120 candidates (hit)")
        tick = progress("contacts", 23)
        for k in range(23):
            tick(f"left #{k} ok")
    lines = err.getvalue().splitlines()
    if quiet:
        assert err.getvalue() == ""
    elif tty:
        assert not [ln for ln in err.getvalue().split("\r") if "planecal campaign: " in ln]
        assert "contacts" in err.getvalue()  # the bar
    else:
        assert lines[:4] == [
            "planecal campaign: stage 1/7 truth ...",
            "planecal campaign: candidates",
            "planecal campaign: candidates: 120 candidates (hit)",
            "planecal campaign: contacts (23 postures)",
        ]
        tenths = lines[4:]
        assert [ln.split(": ", 2)[2].split(" ")[0] for ln in tenths] == [
            f"{n}/23" for n in (3, 6, 9, 12, 15, 18, 21, 23)
        ]
        assert tenths[-1] == "planecal campaign: contacts: 23/23 postures (100 %), left #22 ok"


def test_a_truncated_cache_entry_is_rebuilt_with_one_warning(tmp_path, monkeypatch):
    """A cached pool that fails to load is rebuilt, not a crash; so is one that is not the
    file its statistics describe (size or sha256)."""
    import warnings

    from planecal.calib.design.pool import load_pool
    from planecal.sim.candidates import cache

    monkeypatch.setenv("PLANECAL_CACHE", str(tmp_path / "cache"))
    good = load_pool(write_pool(tmp_path / "good.npz", synthetic_pool(20, seed=2)))
    built = []

    def fake_generate(config, bench, workers, progress, checkpoint):
        built.append(1)
        return good, {"in_pool": len(good)}

    monkeypatch.setattr(cache, "generate_pool", fake_generate)
    from planecal.sim.candidates.config import CandidatesConfig

    cfg = CandidatesConfig()
    _, stats = cache.build_pool(cfg, tmp_path / "a")
    assert stats["cache"] == "miss" and len(built) == 1
    entry = tmp_path / "cache" / "candidates" / stats["cache_key"]
    assert "pool_file" not in stats and "pool_file" in __import__("json").loads(
        (entry / cache.STATS_FILE).read_text()
    )
    _, stats = cache.build_pool(cfg, tmp_path / "b")
    assert stats["cache"] == "hit" and len(built) == 1
    data = (entry / cache.POOL_FILE).read_bytes()
    for damaged in (data[:1000], data[:-1] + bytes([data[-1] ^ 1])):
        (entry / cache.POOL_FILE).write_bytes(damaged)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            pool, stats = cache.build_pool(cfg, tmp_path / "c")
        assert stats["cache"] == "miss" and len(pool) == len(good)
        assert [str(w.message) for w in caught if w.category is cache.CacheWarning]
        assert "rebuilding it" in str(caught[0].message)
    assert len(built) == 3


def _hold_lock(entry: str, started: str, hold_s: float) -> None:
    from planecal.sim.candidates.cache import entry_lock

    with entry_lock(Path(entry)):
        Path(started).write_text("")
        time.sleep(hold_s)
        Path(entry, "pool.npz").write_text("built")


def test_a_second_process_waits_for_the_first_to_build_the_entry(tmp_path):
    """Two processes on one cache key: the second waits for the lock, then sees the build."""
    import multiprocessing as mp
    import warnings

    from planecal.sim.candidates.cache import CacheWarning, entry_lock

    entry, started = tmp_path / "key", tmp_path / "started"
    proc = mp.get_context("spawn").Process(target=_hold_lock, args=(str(entry), str(started), 1.5))
    proc.start()
    try:
        deadline = time.monotonic() + 120
        while not started.exists():
            assert time.monotonic() < deadline and proc.is_alive()
            time.sleep(0.05)
        t0 = time.monotonic()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with entry_lock(entry):
                waited = time.monotonic() - t0
                assert (entry / "pool.npz").read_text() == "built"
        assert waited > 0.5
        assert any(
            w.category is CacheWarning and "waiting for it" in str(w.message) for w in caught
        )
    finally:
        proc.join(30)
    assert proc.exitcode == 0


def test_identify_warns_when_the_calibrated_model_is_worse_than_nominal():
    import warnings

    from planecal.calib.logs.identify_logs import CalibrationWarning, _warn_if_worse

    def stats(z):
        return {"rms": {"z_mm": z}}

    report = {
        "chains": ["left"],
        "urdf": "cal.urdf",
        "left": {"validation": {"before": stats(3.0), "after": stats(4.5)}},
    }
    with pytest.warns(
        CalibrationWarning,
        match=r"worse than the nominal one .*left 3\.00 -> "
        r"4\.50 mm",
    ):
        _warn_if_worse(report)
    report["left"]["validation"]["after"] = stats(1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_if_worse(report)


def test_the_unidentified_error_says_how_many_postures_would_do():
    from planecal.calib.estimation.identify import _more_postures_hint

    hint = _more_postures_hint(15, 58, 4)
    assert "at least 2 more" in hint and "17 or more" in hint and "20 is the fewest" in hint


def test_os_errors_name_the_users_path_not_a_temporary_file(tmp_path, monkeypatch):
    from planecal.cli import os_error_line
    from planecal.core.atomic import atomic_write_text

    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError) as e:
        atomic_write_text(tmp_path / "d", "x")
    assert os_error_line(e.value) == f"cannot write {tmp_path / 'd'}: Is a directory"
    assert not [p for p in tmp_path.iterdir() if p.name != "d"]
    real = os.replace

    def refuse(a, b):
        raise OSError(errno.EACCES, "Permission denied", a)

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError) as e:
        atomic_write_text(tmp_path / "f.txt", "x")
    monkeypatch.setattr(os, "replace", real)
    assert os_error_line(e.value) == f"cannot write {tmp_path / 'f.txt'}: Permission denied"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


TINY = """name = "tiny"
[candidates]
per_chain = 2
chains = ["right"]
target_grid = [1, 2]
probe_attempts = 6
seed = 3
"""


def test_two_processes_on_one_pool_key_build_it_once(tmp_path):
    """`planecal candidates` twice at once on one key: one builds, the other waits, then reads
    the entry (a cache hit), and both folders hold the same pool."""
    import json

    from planecal.calib.design.pool import load_pool

    (tmp_path / "tiny.toml").write_text(TINY)
    env = dict(os.environ, PLANECAL_CACHE=str(tmp_path / "cache"), PLANECAL_JIT="0")
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "planecal.cli",
                "candidates",
                "tiny.toml",
                "--out",
                name,
                "--json",
                "--workers",
                "1",
                "--quiet",
            ],
            cwd=tmp_path,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for name in ("a", "b")
    ]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [e[-2000:] for _, e in outs]
    caches = sorted(json.loads(o)["cache"] for o, _ in outs)
    assert caches == ["hit", "miss"], outs
    a, b = (load_pool(tmp_path / n / "pool.npz") for n in ("a", "b"))
    assert (a.q == b.q).all()


# ---- issue 26 item 4: a damaged study record on `study --resume` -------------------------------

FAULT_STUDY = """\
name = "faults"
kind = "roundtrip"
seeds = [0, 1]
[roundtrip]
train = 30
validation = 2
chains = ["left"]
"""
"""Two one-chain round trips (about 3 s of one core each)."""


def _study_env(tmp: Path, ray_tmp: Path) -> dict:
    """A fresh local Ray of the test's own (never an outer cluster), worker folders in ``tmp``."""
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env.update(
        PLANECAL_CACHE=str(tmp / "cache"),
        RAY_TMPDIR=str(ray_tmp),
        OPENBLAS_NUM_THREADS="1",
        RAY_worker_niceness="0",  # beside other work, Ray's nice-15 workers starve
    )
    return env


@pytest.fixture(scope="module")
def finished_study(tmp_path_factory):
    """(the study file, a finished study folder of it, the env to run more of it in)."""
    import shutil
    import tempfile

    pytest.importorskip("ray", reason="the 'cluster' extra (Ray) is part of 'dev'")
    d = tmp_path_factory.mktemp("study_faults")
    (d / "faults.toml").write_text(FAULT_STUDY)
    ray_tmp = Path(tempfile.mkdtemp(prefix="pcrf", dir="/tmp"))  # Unix sockets: a short path
    env = _study_env(d, ray_tmp)
    p = subprocess.run(
        [sys.executable, "-m", "planecal.cli", "study", "faults.toml", "--out", "done", "--quiet"],
        cwd=d,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    yield d / "faults.toml", d / "done", env
    shutil.rmtree(ray_tmp, ignore_errors=True)


def _flip_last_byte(p: Path) -> None:
    data = p.read_bytes()
    p.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))


def _edit_record(p: Path, fn) -> None:
    import json

    rec = json.loads(p.read_text())
    fn(rec)
    p.write_text(json.dumps(rec))


STUDY_DAMAGE = [
    ("run.json-truncated", "run.json", lambda p: p.write_bytes(p.read_bytes()[:20])),
    ("run.json-empty", "run.json", lambda p: p.write_bytes(b"")),
    ("run.json-random-bytes", "run.json", lambda p: p.write_bytes(os.urandom(300) + b"\xff")),
    ("run.json-a-list", "run.json", lambda p: p.write_text("[1, 2]")),
    ("run.json-no-row", "run.json", lambda p: _edit_record(p, lambda r: r.pop("row"))),
    ("run.json-version", "run.json", lambda p: _edit_record(p, lambda r: r.update(version=99))),
    ("report.json-truncated", "report.json", lambda p: p.write_bytes(p.read_bytes()[:50])),
    ("report.json-deleted", "report.json", lambda p: p.unlink()),
    ("report.json-one-bit", "report.json", _flip_last_byte),
]


@pytest.mark.parametrize(
    "where, damage", [c[1:] for c in STUDY_DAMAGE], ids=[c[0] for c in STUDY_DAMAGE]
)
def test_study_resume_reads_a_damaged_run_record_as_a_run_to_redo(
    finished_study, tmp_path, where, damage
):
    """Each kind of damage to a finished run's folder (its run.json, or a file the record
    lists): the record is not kept, with one StudyWarning naming the damaged run's run.json
    and the run it reruns; the untouched run beside it is kept without a word."""
    import shutil
    import warnings

    from planecal.study import StudyWarning, load_study
    from planecal.study.record import read_kept

    study_file, done, _ = finished_study
    out = tmp_path / "study"
    shutil.copytree(done, out)
    damaged, intact = load_study(study_file).runs()
    damage(out / "runs" / damaged.run_id / where)
    with pytest.warns(StudyWarning) as caught:
        assert read_kept(out, damaged) is None
    text = [str(w.message) for w in caught if w.category is StudyWarning]
    assert len(text) == 1 and "\n" not in text[0], text
    assert text[0].startswith(f"{out / 'runs' / damaged.run_id / 'run.json'}: ")
    assert text[0].endswith(f"; rerunning {damaged.run_id}")
    if where != "run.json":
        assert where in text[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_kept(out, intact)["row"]["status"] == "ok"


def test_study_resume_rebuilds_a_damaged_study_folder(finished_study, tmp_path):
    """`planecal study --resume` on a finished study folder: damaged results, report and
    study.json are rebuilt (no run reruns, Ray not even started); a truncated runs/<id>/run.json
    (issue 26, item 4: it was a traceback) reruns that run with one warning line naming the
    file, keeps the other run byte for byte, and gives the rows of the undamaged study."""
    import json
    import shutil

    study_file, done, env = finished_study
    out = tmp_path / "study"
    shutil.copytree(done, out)
    first, second = (
        json.loads((out / "runs" / f"seed={s}" / "run.json").read_text()) for s in (0, 1)
    )
    rows = json.loads((done / "results.json").read_text())

    def resume():
        return subprocess.run(
            [sys.executable, "-m", "planecal.cli", "study", str(study_file), "--out", str(out)]
            + ["--resume", "--quiet"],
            env=env,
            capture_output=True,
            text=True,
            timeout=900,
        )

    for name in ("results.json", "results.csv", "study.json"):
        (out / name).write_bytes((out / name).read_bytes()[:20])
    (out / "report.md").write_text("")
    p = resume()
    assert p.returncode == 0 and p.stderr == "", p.stderr[-3000:]
    assert json.loads((out / "results.json").read_text()) == rows
    assert (out / "results.csv").read_text() == (done / "results.csv").read_text()
    assert json.loads((out / "study.json").read_text())["runs"] == 2
    assert "runs: 2; finished 2, raised 0, lost 0" in (out / "report.md").read_text()
    bad = out / "runs" / "seed=0" / "run.json"
    kept = (out / "runs" / "seed=1" / "run.json").read_bytes()
    bad.write_bytes(bad.read_bytes()[:20])  # truncate -s 20
    p = resume()
    assert p.returncode == 0, p.stderr[-3000:]
    assert "Traceback" not in p.stderr
    lines = p.stderr.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(
        f"planecal study: warning: {bad}: not a readable run record (JSONDecodeError: "
    )
    assert lines[0].endswith("; rerunning seed=0")
    redone = json.loads(bad.read_text())
    assert redone["finished_at"] > max(first["finished_at"], second["finished_at"])
    assert (out / "runs" / "seed=1" / "run.json").read_bytes() == kept

    def untimed(rs):
        return [{k: v for k, v in r.items() if k != "total_s"} for r in rs]

    assert untimed(json.loads((out / "results.json").read_text())) == untimed(rows)


# ---- a finished campaign folder, corrupted one file at a time, then resumed ----------------


def _truncate(data: bytes) -> bytes:
    return data[: min(20, len(data) // 2)] if data.startswith(b"{") else data[: len(data) // 2]


def _random_bytes(data: bytes) -> bytes:
    return random.Random(len(data)).randbytes(max(64, min(len(data), 4096)))


def _edit_a_number(data: bytes) -> bytes:
    """Valid JSON still, one digit of its content changed (not of its seal): only the seal's
    sha256 can tell."""
    text = data.decode()
    end = text.rfind('"seal"')
    i = next(i for i in range(end // 2, end) if text[i] in "123456789")
    return (text[:i] + str(int(text[i]) % 9 + 1) + text[i + 1 :]).encode()


CORRUPTIONS = {
    "truncated": _truncate,
    "random": _random_bytes,
    "empty": lambda data: b"",
    "edited": _edit_a_number,
}

# (id, file in the folder (a glob: its first match), corruption, the stage --resume computes
# again: the one that wrote the file; for a contact the experiment, which plays it again, for a
# validation posture the validation, which holds it again)
FOLDER_CASES = [
    ("truth-record-truncated", "stages/truth.json", "truncated", "truth"),
    ("pool-record-random", "stages/pool.json", "random", "pool"),
    ("identifiability-record-edited", "stages/identifiability.json", "edited", "identifiability"),
    ("selection-record-truncated", "stages/selection.json", "truncated", "selection"),
    ("experiment-record-random", "stages/experiment.json", "random", "experiment"),
    (
        "identification-record-truncated",
        "stages/identification.json",
        "truncated",
        "identification",
    ),
    ("validation-record-empty", "stages/validation.json", "empty", "validation"),
    ("contact-record-random", "contacts/left_00004.json", "random", "experiment"),
    ("contact-record-edited", "contacts/right_00*.json", "edited", "experiment"),
    ("contact-series-truncated", "contacts/right_00*.npz", "truncated", "experiment"),
    ("validation-posture-truncated", "validation/left_*.json", "truncated", "validation"),
    ("pool-file-truncated", "pool/pool.npz", "truncated", "pool"),
    ("pool-stats-random", "pool/pool_stats.json", "random", "pool"),
    ("selection-curves-random", "figures/right_selection.npz", "random", "selection"),
    ("identification-arrays-truncated", "identification.npz", "truncated", "identification"),
    ("urdf-truncated", "truth.urdf", "truncated", "truth"),
]


def _says(rel: str, stage: str) -> str:
    """How --resume's warning ends for a corrupt ``rel``."""
    if rel.startswith("contacts/"):
        side, row = Path(rel).stem.split("_")
        return f"contact {side} {int(row)} is played again"
    if rel.startswith("validation/"):
        side, row = Path(rel).stem.split("_")
        return f"validation posture {side} {int(row)} is held again"
    return f"the {stage} stage is computed again"


def _records(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for sub in ("stages", "contacts", "validation")
        for p in sorted((folder / sub).iterdir())
    }


def _without_timings(d):
    if isinstance(d, dict):
        return {
            k: _without_timings(v)
            for k, v in d.items()
            if "seconds" not in k and "wall" not in k and k not in ("worker_pid", "seal", "cache")
        }
    if isinstance(d, list):
        return [_without_timings(v) for v in d]
    return d


@pytest.mark.parametrize(
    "pattern, corruption, stage", [c[1:] for c in FOLDER_CASES], ids=[c[0] for c in FOLDER_CASES]
)
def test_resume_rebuilds_what_is_corrupt_in_a_finished_campaign(
    quick_campaign, tmp_path, pattern, corruption, stage
):
    """The session's finished quick campaign, one file corrupted: ``--resume`` (on one
    worker, in this process) names the file in one warning, computes again the stage that
    wrote it (or plays the one contact, holds the one posture again), and ends with the same
    results; every other record is reused byte for byte, and then everything reads sound."""
    from planecal.campaign.folder import CampaignFolder
    from planecal.campaign.integrity import CorruptWarning
    from planecal.campaign.results import STAGES
    from planecal.campaign.run import Campaign
    from planecal.scenario import load_scenario

    work = tmp_path / "run"
    shutil.copytree(quick_campaign, work, ignore=shutil.ignore_patterns("recording.rrd"))
    target = sorted(work.glob(pattern))[0]
    rel = str(target.relative_to(work))
    target.write_bytes(CORRUPTIONS[corruption](target.read_bytes()))
    before = _records(work)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c = Campaign(load_scenario(QUICK), work, resume=True, workers=1)
        c.run()
    said = [str(w.message) for w in caught if issubclass(w.category, CorruptWarning)]
    assert len(said) == 1 and said[0].startswith(f"{target} is corrupt ("), said
    assert said[0].endswith(_says(rel, stage)), said
    changed = {k for k, v in _records(work).items() if before.get(k) != v}
    allowed = {rel, f"stages/{stage}.json"}
    if rel.startswith("contacts/"):
        allowed |= {str(Path(rel).with_suffix(x)) for x in (".json", ".npz")}
    assert rel in changed or not rel.startswith(("stages", "contacts", "validation"))
    assert changed <= allowed, changed - allowed
    if rel.startswith("contacts/"):  # played again: its record is new
        record = str(Path(rel).with_suffix(".json"))
        assert before[record] != _records(work)[record]
    original, resumed = CampaignFolder(quick_campaign), CampaignFolder(work)
    for name in STAGES:
        assert _without_timings(resumed.stage_record(name)["result"]) == _without_timings(
            original.stage_record(name)["result"]
        ), name
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = Campaign(load_scenario(QUICK), work, resume=True, workers=1)
        assert all(again.reusable(name) for name in STAGES)  # all sound, no warning
    if target.suffix == ".npz" and rel.startswith("contacts/"):
        side, row = target.stem.split("_")
        assert resumed.contact_series(side, int(row)) is not None


def test_resume_of_a_corrupt_contact_plays_it_again_and_writes_the_same_report(
    quick_campaign, tmp_path
):
    """Issue 26's case, on the command line: random bytes in contacts/left_00004.json and a
    truncated report.json. ``--resume`` exits 0 with one warning naming the contact, a line
    per stage (stderr is no terminal), report.json the session campaign's number for number,
    and report.md and the recording written again."""
    work = tmp_path / "run"
    shutil.copytree(quick_campaign, work)
    (work / "contacts" / "left_00004.json").write_bytes(random.Random(4).randbytes(300))
    report = work / "report.json"
    report.write_bytes(report.read_bytes()[:100])
    (work / "recording.rrd").unlink()
    p = _run(["campaign", str(QUICK), "--out", str(work), "--resume", "--workers", "1"], tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    lines = p.stderr.splitlines()
    warned = [ln for ln in lines if ": warning: " in ln]
    assert warned == [
        f"planecal campaign: warning: {work}/contacts/left_00004.json is corrupt (not UTF-8 "
        "text): contact left 4 is played again"
    ], p.stderr
    for i, stage in enumerate(("truth", "pool", "identifiability", "selection"), 1):
        assert f"planecal campaign: stage {i}/7 {stage}: finished earlier, reused" in lines
    assert "planecal campaign: stage 5/7 experiment ..." in lines
    assert any(ln.startswith("planecal campaign: stage 5/7 experiment: done in ") for ln in lines)
    tenths = [ln for ln in lines if ln.startswith("planecal campaign: contacts: ")]
    assert 9 <= len(tenths) <= 11 and "(100 %)" in tenths[-1], tenths
    assert "planecal campaign: stage 7/7 validation: finished earlier, reused" in lines
    assert "Traceback" not in p.stderr
    same = subprocess.run(
        [sys.executable, str(QUICK.parents[1] / "scripts" / "compare_reports.py")]
        + [str(quick_campaign / "report.json"), str(report)],
        capture_output=True,
        text=True,
    )
    assert same.returncode == 0, same.stdout[-3000:]
    assert (work / "recording.rrd").stat().st_size > 1_000_000
    assert p.stdout.startswith("campaign 'quick', seed 0: ")
    from planecal.campaign.results import STAGES
    from planecal.campaign.run import Campaign
    from planecal.scenario import load_scenario

    with warnings.catch_warnings():  # what report.md and the recording wrote vouches nothing
        warnings.simplefilter("error")
        again = Campaign(load_scenario(QUICK), work, resume=True, workers=1)
        assert all(again.reusable(name) for name in STAGES)


def test_a_reader_names_a_corrupt_file_in_one_line(quick_campaign, tmp_path):
    """Outside --resume (the report, the recording, a study gathering folders) a corrupt
    record or file stops with a `CorruptRecord` naming it; a record without a seal in a folder
    with campaign.json is refused, and one of an older folder (no campaign.json) is read."""
    from planecal.campaign.folder import CampaignFolder
    from planecal.campaign.integrity import CorruptRecord

    work = tmp_path / "run"
    shutil.copytree(quick_campaign, work, ignore=shutil.ignore_patterns("recording.rrd"))
    folder = CampaignFolder(work)
    first = folder.experiment.contacts[0]
    series = work / "contacts" / f"{first.stem}.npz"
    series.write_bytes(series.read_bytes()[:1000])
    with pytest.raises(
        CorruptRecord, match=f"^{series} is corrupt \\(1000 bytes, \\d+ written\\)$"
    ):
        folder.contact_series(first.side, first.row)
    ident = work / "identification.npz"
    ident.write_bytes(ident.read_bytes()[:500])
    with pytest.raises(CorruptRecord, match=f"^{ident} is corrupt \\(not a readable npz file"):
        folder.identification_arrays()
    (work / "report.json").write_text('{"seed": ')
    with pytest.raises(CorruptRecord, match="report.json is corrupt \\(not valid JSON"):
        folder.report()
    truth = work / "stages" / "truth.json"
    body = json.loads(truth.read_text())
    body.pop("seal")
    truth.write_text(json.dumps(body))
    with pytest.raises(CorruptRecord, match="truth.json is corrupt \\(no seal"):
        _ = folder.truth
    (work / "campaign.json").unlink()  # an older folder: records without a seal are read
    assert folder.truth is not None
