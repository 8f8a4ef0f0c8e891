"""The safety-priority solve alone, per method, on every robot (``wbc bench --no-controller``).

Usage: ``.venv/bin/python benchmarks/bench_solvers.py [--quick] [--robots ...] [--json OUT]``.
"""

import sys

from wbc.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "--no-controller", "--no-peer", "--no-parts", *sys.argv[1:]]))
