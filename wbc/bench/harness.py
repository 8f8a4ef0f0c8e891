"""Timing method and statistics shared by every benchmark row.

Method (why each step is there):

* **Interleaved chunks.** Every variant runs the same ticks; a round walks the trajectory in
  chunks of ``chunk`` ticks and, within a chunk, runs every variant over it in turn (order
  rotated per chunk). Thermal drift, frequency scaling and a neighbour's load then hit every
  variant alike instead of whichever happened to run last.
* **Warm-up excluded.** Each variant first runs the last ``warmup`` ticks untimed (caches,
  lazy imports, solver set-up, warm starts); the trajectory is periodic so tick 0 follows.
* **Per-tick clock.** ``time.perf_counter_ns`` around each call, ``gc.disable()`` while a
  round runs (a collection would land on one unlucky tick of one variant).
* **Statistics.** Median and p99 over all timed ticks of all rounds; the spread between
  rounds as the min/max of the per-round medians.
"""

from __future__ import annotations

import gc
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

import numpy as np

from wbc.errors import InvalidInputError

#: Libraries whose versions are printed with every result: display name → distribution name.
LIBRARIES = {
    "numpy": "numpy",
    "scipy": "scipy",
    "pinocchio": "pin",
    "osqp": "osqp",
    "proxsuite": "proxsuite",
    "qpsolvers": "qpsolvers",
    "pink": "pin-pink",
    "wbc": "wbc",
}


@dataclass(frozen=True)
class TimingConfig:
    """How long and how often to measure.

    Attributes:
        ticks: ticks per round (one period of the trajectory).
        chunk: ticks each variant runs before the next variant takes over.
        rounds: timed passes over the trajectory.
        warmup: untimed ticks per variant before the first round.
    """

    ticks: int = 2000
    chunk: int = 100
    rounds: int = 5
    warmup: int = 200

    def __post_init__(self) -> None:
        if self.ticks < 1 or self.chunk < 1 or self.rounds < 1 or self.warmup < 0:
            raise InvalidInputError(f"invalid timing configuration {self}")


QUICK = TimingConfig(ticks=300, chunk=50, rounds=2, warmup=50)


@dataclass
class Variant:
    """One row: ``tick(k)`` is timed; ``observe(k, output)`` runs untimed in the first round.

    Attributes:
        name: row label (e.g. ``"kkt"``, ``"qpsolvers:osqp"``, ``"pink:daqp"``).
        tick: does the work of tick ``k`` and returns its output.
        observe: records the output for the accuracy figures (outside the timed section).
        samples_ns: filled by :func:`run_interleaved`, one array of tick times per round.
    """

    name: str
    tick: Callable[[int], Any]
    observe: Callable[[int, Any], None] | None = None
    samples_ns: list[np.ndarray] = field(default_factory=list)


def run_interleaved(variants: list[Variant], config: TimingConfig) -> None:
    """Time every variant over the same ticks, interleaved in chunks (see module docstring)."""
    T = config.ticks
    for variant in variants:
        for k in range(T - min(config.warmup, T), T):
            variant.tick(k)
        variant.samples_ns = []
    starts = range(0, T, config.chunk)
    for round_index in range(config.rounds):
        buffers = {id(v): np.empty(T, dtype=np.int64) for v in variants}
        observe = round_index == 0
        gc.collect()
        gc.disable()
        try:
            for c, start in enumerate(starts):
                shift = (c + round_index) % len(variants)
                for variant in variants[shift:] + variants[:shift]:
                    _run_chunk(variant, start, min(start + config.chunk, T), buffers, observe)
        finally:
            gc.enable()
        for variant in variants:
            variant.samples_ns.append(buffers[id(variant)])


def _run_chunk(
    variant: Variant, start: int, stop: int, buffers: dict[int, np.ndarray], observe: bool
) -> None:
    buf = buffers[id(variant)]
    tick, clock = variant.tick, time.perf_counter_ns
    record = variant.observe if observe else None
    for k in range(start, stop):
        t0 = clock()
        out = tick(k)
        buf[k] = clock() - t0
        if record is not None:
            record(k, out)


def timing_stats(samples_ns: list[np.ndarray]) -> dict[str, Any]:
    """Median, p99 (µs) over all ticks and the spread of the per-round medians."""
    pooled = np.concatenate(samples_ns) / 1e3
    medians = [float(np.median(s) / 1e3) for s in samples_ns]
    return {
        "median_us": float(np.median(pooled)),
        "p99_us": float(np.percentile(pooled, 99)),
        "rounds": {"medians_us": medians, "min_us": min(medians), "max_us": max(medians)},
        "ticks": int(pooled.size),
    }


def machine_info() -> dict[str, Any]:
    """CPU model (from ``/proc/cpuinfo``), core count, OS, Python, and the load at start."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = list(os.getloadavg())
    except OSError:
        load = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "load_average": load,
    }


def library_versions() -> dict[str, str | None]:
    """Installed versions of :data:`LIBRARIES` (``None`` when a library is missing)."""
    out: dict[str, str | None] = {}
    for name, distribution in LIBRARIES.items():
        try:
            out[name] = metadata.version(distribution)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out
