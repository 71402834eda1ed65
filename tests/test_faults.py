"""Fault suite (issue 26, part A): the CLI refuses bad input cleanly.

Every case runs ``python -m planecal.cli`` in a fresh folder on one bad input and checks that it
exits 2 with ONE stderr line that names what is wrong (the option or the file) and what would be
valid, no traceback, and that nothing new or half-written is left on disk: neither in the
folder it ran in nor beside its inputs. Each case fails at argument checking or file reading.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import textwrap
import time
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
    return d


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
    build_parser()  # every subcommand's imports, once, before the forks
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
    assert len(CASES) >= 48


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
