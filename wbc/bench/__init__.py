"""Benchmarks of wbc: the solvers and the whole control tick, side by side with pink.

Modules: :mod:`~wbc.bench.harness` (timing method, statistics, machine and versions),
:mod:`~wbc.bench.trajectories` (the slowly varying test trajectory),
:mod:`~wbc.bench.solvers`, :mod:`~wbc.bench.controller`, :mod:`~wbc.bench.peer_pink` (the rows),
:mod:`~wbc.bench.accuracy`, :mod:`~wbc.bench.suite` (one run) and :mod:`~wbc.bench.report`.
The ``benchmarks/`` scripts and ``wbc bench`` call :func:`wbc.bench.suite.run_suite`.
"""
