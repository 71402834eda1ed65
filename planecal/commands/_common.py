"""Small helpers the subcommands share: JSON output, chain lists, checked numbers, seeds and
paths, and the options every subcommand has (``--quiet``).

Every argument is checked where argparse parses it, so that bad usage exits 2 before anything is
computed or created on disk. Building the parser imports nothing heavy (no numpy, no
`planecal.models` or `planecal.calib`): ``planecal --help`` and a usage error cost well under a
CPU second (tests/test_cli.py checks the modules it loads).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from planecal.core.errors import PlanecalError

REAL_LOGS_ENV = "PLANECAL_REAL_LOGS"
"""Environment variable that overrides where the real TALOS logs are."""
REAL_LOGS_DEFAULT = (
    Path(__file__).resolve().parents[2].parent / "shared/reference/talos_real_contacts"
)
"""``../shared/reference/talos_real_contacts`` beside the repository root."""


def reference_logs_dir(must_exist: bool = True) -> Path:
    """Folder of the real TALOS table-contact logs (read there, never copied into the repo)."""
    path = Path(os.environ.get(REAL_LOGS_ENV) or REAL_LOGS_DEFAULT)
    if must_exist and not (path / "left_train.csv").is_file():
        raise PlanecalError(
            f"the real TALOS logs are not at {path} (set {REAL_LOGS_ENV} to "
            "the folder holding left_train.csv, ...)"
        )
    return path


def chains_arg(text: str) -> tuple[str, ...]:
    """``left``, ``right``, ``both`` or a comma list -> chain sides."""
    from planecal.models import CHAIN_NAMES  # here: the parser is built without the models

    if text == "both":
        return CHAIN_NAMES
    sides = tuple(s.strip() for s in text.split(",") if s.strip())
    bad = [s for s in sides if s not in CHAIN_NAMES]
    if not sides or bad:
        raise argparse.ArgumentTypeError(
            f"invalid chain {text!r}; valid: left, right, both (or a comma list)"
        )
    return sides


def _number(text: str, kind, valid, what: str):
    """``kind(text)`` if it parses and ``valid`` holds, else an argparse error naming ``what``."""
    try:
        v = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not valid(v):
        raise argparse.ArgumentTypeError(f"expected {what}, got {v}")
    return v


def positive_int(text: str) -> int:
    return _number(text, int, lambda v: v > 0, "a positive integer")


def nonneg_float(text: str) -> float:
    return _number(text, float, lambda v: math.isfinite(v) and v >= 0, "a finite number >= 0")


def finite_float(text: str) -> float:
    return _number(text, float, math.isfinite, "a finite number")


SEED_LIMIT = 2**32
"""Seeds are integers in [0, 2**32): what numpy's SeedSequence takes, as study files' seeds."""


def seed_arg(text: str) -> int:
    """A seed: an integer in [0, 2**32)."""
    return _number(text, int, lambda v: 0 <= v < SEED_LIMIT, "a seed: an integer in [0, 2**32)")


def int_at_least(low: int, what: str = ""):
    """An argparse type: an integer >= ``low`` (``what`` says why, in the message)."""

    def parse(text: str) -> int:
        return _number(
            text, int, lambda v: v >= low, f"an integer >= {low}" + (f" ({what})" if what else "")
        )

    parse.__name__ = f"int_at_least_{low}"
    return parse


def float_within(low: float, high: float, unit: str = ""):
    """An argparse type: a finite number in [low, high]."""

    def parse(text: str) -> float:
        return _number(
            text,
            float,
            lambda v: math.isfinite(v) and low <= v <= high,
            f"a number in [{low:g}, {high:g}]{' ' + unit if unit else ''}",
        )

    parse.__name__ = "float_within"
    return parse


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _writable_folder(where: Path, path: Path, what: str) -> None:
    """``where``, the folder ``path`` would be made in or written into, can be written."""
    if not where.is_dir():
        raise argparse.ArgumentTypeError(
            f"cannot write {what} {str(path)!r}: {str(where)!r} is a file (Not a directory)"
        )
    if not os.access(where, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(
            f"cannot write {what} {str(path)!r}: {str(where)!r} is not writable (Permission denied)"
        )


def output_dir(text: str) -> Path:
    """An output folder: a folder, or a path where one can be made (checked before any work)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a folder path, got an empty string")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(
            f"{text!r} is a file (Not a directory); expected a folder to write into"
        )
    if path.is_dir():
        _writable_folder(path, path, "into folder")
    else:
        _writable_folder(_nearest_existing(path.parent), path, "folder")
    return path


def output_file(text: str) -> Path:
    """An output file: not a folder, in a folder that is, or can be made, writable."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a file path, got an empty string")
    path = Path(text)
    if path.is_dir() or text.endswith(os.sep):
        raise argparse.ArgumentTypeError(f"{text!r} is a directory; expected a file path")
    _writable_folder(_nearest_existing(path.parent), path, "file")
    return path


def input_file(what: str):
    """An argparse type: an existing file (a folder or a missing path is refused, naming it)."""

    def parse(text: str) -> Path:
        path = Path(text)
        if not text.strip():
            raise argparse.ArgumentTypeError(f"expected a {what} file path, got an empty string")
        if path.is_dir():
            raise argparse.ArgumentTypeError(
                f"{what} file {text!r} is a directory; expected a {what} file"
            )
        if not path.exists():
            raise argparse.ArgumentTypeError(f"{what} file {text!r} does not exist")
        return path

    parse.__name__ = f"{what.replace(' ', '_')}_file"
    return parse


def add_chains_argument(
    p: argparse.ArgumentParser,
    required: bool = False,
    default=("left", "right"),
    help: str = "left, right or both",
) -> None:
    """``--chains`` (documented), with ``--chain`` accepted as the same option."""
    kw = {"required": True} if required else {"default": default}
    p.add_argument(
        "--chains", "--chain", dest="chains", type=chains_arg, metavar="CHAINS", help=help, **kw
    )


def add_quiet_argument(p: argparse.ArgumentParser, help: str = "no progress bars") -> None:
    p.add_argument("--quiet", "-q", action="store_true", help=help)


def progress_disabled(quiet: bool) -> bool | None:
    """The progress bars' ``disable`` (tqdm's): off with ``--quiet``, and when stderr is not a
    terminal (no bar frames in log files)."""
    return True if quiet or not sys.stderr.isatty() else None


def add_scenario_arguments(
    p: argparse.ArgumentParser,
    scenario_help: str,
    out_help: str,
    dest: str = "scenario",
    metavar: str = "SCENARIO.toml",
) -> None:
    """The positional input file (a scenario, or a study) and the required ``--out DIR``."""
    p.add_argument(dest, type=input_file(dest), metavar=metavar, help=scenario_help)
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR", help=out_help)


def dumps(obj) -> str:
    """The JSON text a subcommand prints (`planecal.core.jsonio.to_jsonable`, indent 2)."""
    from planecal.core import jsonio  # here: it imports numpy

    return jsonio.dumps(obj, indent=2)


def print_json(obj) -> None:
    sys.stdout.write(dumps(obj) + "\n")


class StderrProgress:
    """``progress(stage, total) -> tick(label)`` (`planecal.campaign.Progress`) on stderr: a
    tqdm bar per stage on a terminal, each closed when the next opens; elsewhere (a log file, a
    pipe) a line as each opens, then a line per tick of a bar without a total and per 10 % of
    one with a total. `note` prints a line off a terminal only (the bars say it on one).
    ``--quiet``: nothing."""

    def __init__(self, quiet: bool, unit: Callable[[str, int | None], str], prefix: str):
        self.quiet, self.unit, self.prefix = quiet, unit, prefix
        self.lines = not quiet and not sys.stderr.isatty()
        self.bars: list = []

    def note(self, text: str) -> None:
        """One line (off a terminal, not quiet)."""
        if self.lines:
            print(f"{self.prefix}: {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Close the open bar, if any."""
        for b in self.bars:
            b.close()
        self.bars.clear()

    def __call__(self, stage: str, total: int | None) -> Callable[[str], None]:
        self.close()
        unit = self.unit(stage, total)
        if self.lines:
            return self._lines(stage, total, unit)
        from tqdm import tqdm

        bar = tqdm(
            total=total,
            desc=stage,
            unit=unit,
            file=sys.stderr,
            disable=self.quiet or None,
            dynamic_ncols=True,
            leave=False,
        )
        self.bars.append(bar)

        def tick(label: str) -> None:
            bar.set_postfix_str(label, refresh=False)
            bar.update(1)

        return tick

    def _lines(self, stage: str, total: int | None, unit: str) -> Callable[[str], None]:
        self.note(stage + (f" ({total} {unit}s)" if total else ""))
        done = [0]
        step = max(1, -(-total // 10)) if total else 1

        def tick(label: str) -> None:
            done[0] += 1
            n = done[0]
            if total and (n % step == 0 or n == total):
                self.note(f"{stage}: {n}/{total} {unit}s ({100 * n / total:.0f} %), {label}")
            elif not total:
                self.note(f"{stage}: {label}")

        return tick


@contextlib.contextmanager
def progress_bars(
    quiet: bool, unit: Callable[[str, int | None], str], prefix: str = "planecal"
) -> Iterator[StderrProgress]:
    """A `StderrProgress` for the block (the last bar closed when it ends); ``unit(stage,
    total)`` names what a tick counts, ``prefix`` starts each line (``planecal campaign``)."""
    progress = StderrProgress(quiet, unit, prefix)
    try:
        yield progress
    finally:
        progress.close()
