"""One installed name, and imports that go one way: checked on the source and on a built wheel.

The user's top-level folders calib/, sim/ and models/ are the subpackages planecal.calib,
planecal.sim and planecal.models (pyproject's package-dir); nothing else may be importable as a
top-level name, and a layer may only import the layers below it.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PACKAGE_DIR = PYPROJECT["tool"]["setuptools"]["package-dir"]


def _module_files() -> dict[str, Path]:
    """Every module of the installed package by its dotted name, from the package-dir map."""
    out = {}
    for pkg, folder in PACKAGE_DIR.items():
        for f in (ROOT / folder).rglob("*.py"):
            rel = f.relative_to(ROOT / folder).with_suffix("").parts
            name = ".".join((pkg, *rel))
            if name.endswith(".__init__"):
                name = name[: -len(".__init__")]
            if not any(name.startswith(p + ".") for p in PACKAGE_DIR if p != pkg
                       and p.startswith(pkg + ".")):  # planecal/ holds no calib/, sim/, models/
                out[name] = f
    return out


MODULES = _module_files()


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
    return names


def test_every_package_folder_is_listed_in_pyproject():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    found = {name for name, f in MODULES.items() if f.name == "__init__.py"}
    assert found == listed


@pytest.mark.parametrize("name", ["calib", "sim", "models"])
def test_no_generic_top_level_import_in_the_source(name):
    offenders = [m for m, f in MODULES.items()
                 if any(i == name or i.startswith(name + ".") for i in _imports(f))]
    assert offenders == []


# layer -> what it must never import (the one-way order: app -> sim -> calib -> models)
FORBIDDEN = {
    "planecal.models": ("planecal.calib", "planecal.sim", "planecal.campaign", "mujoco"),
    "planecal.calib": ("planecal.sim", "planecal.campaign", "planecal.commands", "planecal.plots",
                       "planecal.scenario", "planecal.config", "mujoco"),
    "planecal.sim": ("planecal.campaign", "planecal.commands", "planecal.plots",
                     "planecal.scenario", "planecal.config", "planecal.cli"),
}


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layers_import_one_way(layer):
    bad = {m: sorted(i for i in _imports(f) if i.startswith(FORBIDDEN[layer]))
           for m, f in MODULES.items() if m == layer or m.startswith(layer + ".")}
    assert {m: v for m, v in bad.items() if v} == {}


def test_importing_planecal_leaves_the_environment_alone(tmp_path):
    code = ("import os; before = dict(os.environ); import planecal, planecal.calib, "
            "planecal.sim, planecal.models; assert dict(os.environ) == before, "
            "set(os.environ) ^ set(before)")
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True)


def test_only_planecal_is_importable_from_the_install(tmp_path):
    code = ("import planecal.calib, planecal.sim, planecal.models\n"
            "for name in ('calib', 'sim', 'models'):\n"
            "    try:\n"
            "        __import__(name)\n"
            "    except ModuleNotFoundError:\n"
            "        continue\n"
            "    raise SystemExit(f'{name} is importable')\n")
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, check=True)


@pytest.mark.slow
def test_the_wheel_holds_only_planecal(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                          str(tmp_path), str(ROOT)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    (wheel,) = tmp_path.glob("planecal-*.whl")
    tops = {n.split("/")[0] for n in zipfile.ZipFile(wheel).namelist()}
    assert {t for t in tops if not t.endswith(".dist-info")} == {"planecal"}
    names = set(zipfile.ZipFile(wheel).namelist())
    for must in ("planecal/calib/model/kinematics.py", "planecal/sim/world/scene.py",
                 "planecal/models/talos/LICENSE", "planecal/sim/candidates/posture_ik.py"):
        assert must in names
