"""Build hook: ship the top-level ``robots/`` folder inside the package as ``wbc/_robots``.

The repository keeps its robot descriptions in ``robots/`` (beside ``wbc/``), where URDF tools
and the editable checkout find them; a wheel has no such folder, so ``build_py`` copies it
into the built package. :func:`wbc.robots_catalog.robots_dir` looks in both places.
Everything else is in ``pyproject.toml``.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROBOTS = Path(__file__).resolve().parent / "robots"


class BuildPyWithRobots(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the checkout's robots/ directly
        target = Path(self.build_lib) / "wbc" / "_robots"
        shutil.copytree(
            ROBOTS, target, dirs_exist_ok=True, ignore=shutil.ignore_patterns("__pycache__")
        )


setup(cmdclass={"build_py": BuildPyWithRobots})
