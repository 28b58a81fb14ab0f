"""Packaging: the wheel carries everything the product needs, and ``planning`` stays light.

See docs/architecture.md "Layout" and "Packaging".
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]
HEAVY = ("textual", "pybullet", "rerun", "torch", "cv2")


def _source_packages() -> set[str]:
    """Every package folder (one with ``__init__.py``) of the product, as a dotted name."""
    names = set()
    for top in ("planning", "vision", "drivers", "dbrp_console"):
        for init in (ROOT / top).rglob("__init__.py"):
            names.add(".".join(init.parent.relative_to(ROOT).parts))
    return names


def test_pyproject_lists_every_package():
    listed = set(SETUPTOOLS["packages"])
    missing = _source_packages() - listed
    assert not missing, f"pyproject.toml [tool.setuptools] packages lacks {sorted(missing)}"
    assert SETUPTOOLS["package-dir"] == {"dbrp_scenes": "scenes"}
    assert listed - _source_packages() == {"dbrp_scenes"}


def _import_all(package: str) -> dict:
    """Import every module of ``package`` in a fresh interpreter (so nothing this test process
    loaded counts) and report how many there were and which top-level packages got loaded."""
    code = textwrap.dedent(
        f"""
        import importlib, json, pkgutil, sys
        pkg = importlib.import_module({package!r})
        mods = [m.name for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")]
        for name in mods:
            importlib.import_module(name)
        tops = sorted({{m.split(".")[0] for m in sys.modules}})
        print(json.dumps({{"modules": len(mods), "loaded": tops}}))
        """
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_planning_imports_none_of_the_heavy_dependencies():
    """Every module of ``planning`` imports with numpy and scipy alone."""
    got = _import_all("planning")
    assert got["modules"] > 20, got  # the walk really found the submodules
    heavy = sorted(set(got["loaded"]) & set(HEAVY))
    assert heavy == [], f"importing planning pulled in {heavy}"
    upward = sorted(set(got["loaded"]) & {"drivers", "vision", "dbrp_console", "tools"})
    assert upward == [], f"planning imports upwards: {upward}"


@pytest.mark.parametrize("package", ["drivers", "vision"])
def test_drivers_and_vision_import_only_downwards(package):
    """docs/architecture.md "Layout": drivers and vision import planning, never each other,
    the console or the repository tools."""
    got = _import_all(package)
    other = {"drivers": "vision", "vision": "drivers"}[package]
    upward = sorted(set(got["loaded"]) & {other, "dbrp_console", "tools", "textual"})
    assert upward == [], f"{package} imports upwards or sideways: {upward}"


def _copy_source(dest: Path) -> Path:
    """The files a build reads (pyproject, README, the packages and scenes/), copied away from
    the checkout so that no ``build/`` folder, stale or new, is left in (or read from) it."""
    dest.mkdir()
    shutil.copy2(ROOT / "pyproject.toml", dest)
    shutil.copy2(ROOT / PYPROJECT["project"]["readme"], dest)
    tops = {p.split(".")[0] for p in SETUPTOOLS["packages"]}
    tops = {SETUPTOOLS["package-dir"].get(t, t) for t in tops}
    for top in sorted(tops):
        shutil.copytree(ROOT / top, dest / top, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _run(cmd: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env, timeout=600)
    assert out.returncode == 0, f"{' '.join(cmd)} -> {out.returncode}\n{out.stdout}\n{out.stderr}"
    return out


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_checkout(tmp_path):
    """Build the wheel, install it without ``-e`` into a fresh virtual environment, and run
    ``dbrp plan`` on the bundled demo scene and ``dbrp-console --help`` from a folder outside
    the checkout.

    The wheel goes in with ``--no-deps``: installing its dependencies from scratch would pull a
    multi-GB CUDA build of torch (only ``pip install torch==2.13.0`` takes the local CPU build)
    and needs the network. Instead a ``.pth`` file in the fresh environment names the running
    interpreter's site-packages, so the dependencies already installed there are importable.
    A plain path line in a ``.pth`` adds that folder to ``sys.path`` but does not process the
    ``.pth`` files inside it, so the checkout's editable install (its finder) stays inactive:
    the test checks that ``planning``, ``drivers``, ``dbrp_console`` and the data files all
    resolve inside the fresh environment, not the checkout.
    """
    src = _copy_source(tmp_path / "src")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DBRP_CATALOGUE")}
    _run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp_path / "dist"),
         str(src)],
        tmp_path,
        env,
    )  # fmt: skip
    (wheel,) = (tmp_path / "dist").glob("dbrp-*.whl")
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp_path, env)
    py = venv / "bin" / "python"
    _run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
         str(wheel)],
        tmp_path,
        env,
    )  # fmt: skip
    purelib = Path(_run([str(py), "-c", _PURELIB], tmp_path, env).stdout.strip())
    deps = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    (purelib / "_dbrp_test_deps.pth").write_text("\n".join(dict.fromkeys(deps)) + "\n")

    outside = tmp_path / "elsewhere"
    outside.mkdir()
    where = json.loads(_run([str(py), "-c", _WHERE], outside, env).stdout)
    for name, path in where.items():
        assert Path(path).is_relative_to(venv), f"{name} resolved outside the venv: {path}"
        assert not Path(path).is_relative_to(ROOT), f"{name} resolved in the checkout: {path}"

    demo = where["demo"]
    plan = _run(
        [str(venv / "bin" / "dbrp"), "plan", demo, "--budget", "2000", "--seed", "0", "--json",
         "-o", "plan.json"],
        outside,
        env,
    )  # fmt: skip
    result = json.loads(plan.stdout)
    assert result["format"] == "dbrp-plan/1" and result["actions"] and result["cost"] > 0
    _run([str(venv / "bin" / "dbrp"), "validate", demo, "plan.json"], outside, env)
    print(f"wheel {wheel.name}: dbrp plan on {demo}: {len(result['actions'])} actions, "
          f"cost {result['cost']:.3f}")  # fmt: skip

    bad = outside / "bad.json"
    bad.write_text("{}")
    over = subprocess.run(
        [str(venv / "bin" / "dbrp"), "plan", demo, "--budget", "10"],
        capture_output=True, text=True, cwd=outside, env={**env, "DBRP_CATALOGUE": str(bad)},
    )  # fmt: skip
    assert over.returncode == 2 and "bad.json" in over.stderr, over.stderr

    helped = _run([str(venv / "bin" / "dbrp-console"), "--help"], outside, env)
    assert "usage: dbrp-console" in helped.stdout and "--resume" in helped.stdout


_PURELIB = "import sysconfig; print(sysconfig.get_paths()['purelib'])"

# Imports every installed module (a subpackage missing from the wheel fails here) and prints
# where the packages and the bundled files resolved.
_WHERE = """
import importlib, importlib.resources, json, pkgutil
import dbrp_console, drivers, planning, vision
from planning.catalogue import default_catalogue_path
from drivers.profile import default_profile_path
from planning.resources import bundled_file
for pkg in (planning, drivers, vision, dbrp_console):
    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
        importlib.import_module(m.name)
print(json.dumps({
    "planning": planning.__file__, "drivers": drivers.__file__,
    "dbrp_console": dbrp_console.__file__, "catalogue": str(default_catalogue_path()),
    "profile": str(default_profile_path()), "demo": str(bundled_file("demo.scene.json")),
    "tcss": str(importlib.resources.files("dbrp_console") / "console.tcss"),
}))
"""
