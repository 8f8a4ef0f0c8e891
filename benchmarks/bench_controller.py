"""The whole ``UnifiedController.step()`` per method on every robot (``wbc bench --no-solve``).

Usage: ``.venv/bin/python benchmarks/bench_controller.py [--quick] [--robots ...] [--json OUT]``.
"""

import sys

from wbc.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "--no-solve", "--no-peer", *sys.argv[1:]]))
