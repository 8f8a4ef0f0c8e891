"""pink's ``solve_ik`` (a simpler job) beside the kept-alive wbc controller ticks.

Usage: ``.venv/bin/python benchmarks/bench_peer_pink.py [--quick] [--robots ...] [--json OUT]``.
"""

import sys

from wbc.cli import main

if __name__ == "__main__":
    methods = ["--methods", "paper", "kkt", "osqp", "proxsuite"]
    sys.exit(main(["bench", "--no-solve", "--no-parts", *methods, *sys.argv[1:]]))
