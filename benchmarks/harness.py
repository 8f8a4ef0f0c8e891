"""The timing method and statistics live in :mod:`wbc.bench.harness` (importable by ``wbc
bench``); this script prints what every report starts with: machine and library versions.

Usage: ``.venv/bin/python benchmarks/harness.py``.
"""

import json

from wbc.bench.harness import library_versions, machine_info

if __name__ == "__main__":
    print(json.dumps({"machine": machine_info(), "versions": library_versions()}, indent=2))
