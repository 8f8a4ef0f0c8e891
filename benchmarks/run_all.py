"""One full run, every row side by side; writes results.{json,md,png} beside this script.

Usage: ``.venv/bin/python benchmarks/run_all.py [--quick] [--robots ...]``. Wants a quiet
machine (1-min load < 1): the report prints the load at start and end.
"""

import sys
from pathlib import Path

from wbc.cli import main

if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    outputs = [
        "--json",
        str(here / "results.json"),
        "--markdown",
        str(here / "results.md"),
        "--plot",
        str(here / "results.png"),
    ]
    sys.exit(main(["bench", *outputs, *sys.argv[1:]]))
