"""Packaging: the built wheel carries the shipped robots and runs from outside the checkout;
the core imports and runs without the optional dependencies.

The wheel is built by scikit-build-core. Compiling the C++ core takes minutes on the 2-core
VM, so outside CI the wheel is built without it (``WBC_BUILD_CORE=OFF``); with ``CI=true`` it
is compiled in and imported from the installed wheel, outside the checkout.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: What a source distribution of wbc holds (the wheel is built from a copy of these alone, so
#: that the build sees neither the checkout's caches nor its tests).
SOURCES = (
    "pyproject.toml",
    "CMakeLists.txt",
    "src",
    "README.md",
    "LICENSE",
    "CHANGELOG.md",
    "constraints.txt",
    "wbc",
    "robots",
)


#: Build the compiled core into the test wheel (slow), as CI does.
WITH_CORE = os.environ.get("CI") == "true"


def _pip_can_build() -> str | None:
    for module in ("scikit_build_core", "nanobind"):
        try:
            __import__(module)
        except ImportError:
            return f"{module} is not installed (pip install 'wbc[test]')"
    if subprocess.run([sys.executable, "-m", "pip", "--version"], capture_output=True).returncode:
        return "pip is not available"
    return None


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Build the wheel from a copy of the sources, install it (no deps) into a target folder."""
    reason = _pip_can_build()
    if reason:
        pytest.skip(reason)
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(path, src / name)
    dist = base / "dist"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(dist),
            *([] if WITH_CORE else ["--config-settings=cmake.define.WBC_BUILD_CORE=OFF"]),
            str(src),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    (wheel,) = dist.glob("wbc-*.whl")
    target = base / "site"
    # --no-deps: offline; the shared dependencies come from this interpreter's site-packages.
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    return wheel, target


# `make test` installs the checkout in editable mode. scikit-build-core's editable install puts
# a finder on sys.meta_path (and the checkout on sys.path) that outranks PYTHONPATH, so the
# subprocess would import the checkout's `wbc` and `_wbc_core` instead of the wheel's: drop both.
_ONLY_THE_WHEEL = f"""
import sys
sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__name__.startswith("ScikitBuild")]
sys.path[:] = [p for p in sys.path if p != {str(ROOT)!r}]
"""


def _run_outside(target: Path, code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(target)  # the installed wheel, not the checkout
    return subprocess.run(
        [sys.executable, "-c", _ONLY_THE_WHEEL + textwrap.dedent(code)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_wheel_holds_the_robots_the_license_and_py_typed(installed: tuple[Path, Path]) -> None:
    wheel, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "wbc/_robots/planar4/planar4.urdf" in names
    assert "wbc/py.typed" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    metadata = zipfile.ZipFile(wheel).read("wbc-0.1.0.dist-info/METADATA").decode()
    assert "License-Expression: BSD-3-Clause" in metadata
    assert "Classifier: Typing :: Typed" in metadata
    # Ranges, not exact pins, in the wheel's requirements.
    requires = [line for line in metadata.splitlines() if line.startswith("Requires-Dist:")]
    assert requires and not any("==" in line.split(";")[0] for line in requires)


def test_installed_wheel_loads_planar4_and_runs_a_scenario(
    installed: tuple[Path, Path], tmp_path: Path
) -> None:
    _, target = installed
    result = _run_outside(
        target,
        f"""
        import json, pathlib, sys
        import wbc
        from wbc.cli import main
        root = pathlib.Path({str(ROOT)!r})
        assert not pathlib.Path(wbc.__file__).is_relative_to(root), wbc.__file__
        robot = wbc.load_robot("planar4")
        assert robot.nv == 4 and robot.urdf_path.is_relative_to(pathlib.Path(wbc.__file__).parent)
        code = main(["reproduce", "collision", "--quick", "--no-progress",
                     "--forearm", "paper-fit", "--out", {str(tmp_path / "out")!r}])
        summary = json.loads((pathlib.Path({str(tmp_path / "out")!r}) / "collision"
                              / "summary.json").read_text())
        print("OK", code, wbc.__file__, summary["runs"]["no_reaction"]["peak_force"])
    """,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    last = result.stdout.strip().splitlines()[-1].split()
    assert last[0] == "OK" and last[1] == "0"
    assert last[2].startswith(str(target))
    assert float(last[3]) == pytest.approx(67.78, rel=0.02)


@pytest.mark.skipif(not WITH_CORE, reason="the wheel is built without the core outside CI")
def test_installed_wheel_carries_a_working_compiled_core(
    installed: tuple[Path, Path], tmp_path: Path
) -> None:
    """The core in the wheel imports outside the checkout and computes Pinocchio's Jacobian."""
    wheel, target = installed
    assert any(n.startswith("_wbc_core.") for n in zipfile.ZipFile(wheel).namelist())
    result = _run_outside(
        target,
        """
        import numpy as np, pinocchio as pin, _wbc_core, wbc
        from wbc.compiled.model_export import compiled_kinematics
        robot = wbc.load_robot("planar4")
        kin = compiled_kinematics(robot.model)
        q = np.array([0.3, 0.6, 0.5, 0.4])
        robot.update(q)
        kin.update(q)
        frame = robot.model.getFrameId(robot.ee_frame)
        J = pin.getFrameJacobian(robot.model, robot.data, frame, pin.LOCAL_WORLD_ALIGNED)
        print("CORE", _wbc_core.__file__, np.abs(kin.frame_jacobian(frame, 2) - J).max())
        """,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    _, path, error = result.stdout.strip().splitlines()[-1].split()
    assert path.startswith(str(target)) and float(error) < 1e-12


BLOCKED = ("osqp", "proxsuite", "qpsolvers", "meshcat", "matplotlib", "tqdm", "mujoco", "pink")


def test_core_works_without_the_optional_dependencies(tmp_path: Path) -> None:
    """``import wbc``, load_robot and a kkt tick with every optional package unimportable;
    asking for an optional feature names the extra to install."""
    code = f"""
        import importlib.abc, sys
        BLOCKED = {BLOCKED!r}

        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
                return None

        sys.meta_path.insert(0, Block())
        import numpy as np
        import wbc
        from wbc.cli import main
        robot = wbc.load_robot("planar4")
        controller = wbc.UnifiedController(robot, wbc.ControllerConfig(method="kkt"))
        command = controller.step(np.array([0.3, 0.6, 0.5, 0.4]), np.zeros(4),
                                  contacts=[wbc.Contact("link2", force=[0.0, 20.0, 0.0])],
                                  mode="autonomous", target=np.array([0.9, 0.9]))
        assert np.all(np.isfinite(command.qdot))
        try:
            wbc.make_solver("osqp")
        except ValueError as err:
            print("SOLVER", err)
        print("REPRODUCE", main(["reproduce", "collision", "--quick", "--out", {str(tmp_path)!r}]))
        print("LOADED", sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED))
    """
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    lines = dict(line.split(" ", 1) for line in result.stdout.strip().splitlines())
    assert "wbc[qp]" in lines["SOLVER"] and "osqp" in lines["SOLVER"]
    assert lines["REPRODUCE"] == "2"
    assert lines["LOADED"] == "[]"
    err = result.stderr.strip().splitlines()
    assert len(err) == 1 and "wbc[sim]" in err[0], result.stderr
    assert not any(tmp_path.iterdir())  # nothing written before the missing extra was found


def test_version_is_the_same_in_pyproject_and_the_package() -> None:
    import tomllib

    import wbc

    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert pyproject["project"]["version"] == wbc.__version__


def test_missing_optional_module_names_the_extra() -> None:
    from wbc._optional import MissingDependencyError, missing_message, require

    assert "pip install 'wbc[sim]'" in missing_message("matplotlib", "the plots")
    assert "pip install 'wbc[qp]'" in missing_message("osqp", "method 'osqp'")
    assert "pip install pyyaml" in missing_message("yaml", "reading c.yaml")
    with pytest.raises(MissingDependencyError, match="needs the optional dependency"):
        require("wbc_no_such_module", "a test")
