"""The small timings behind code choices that the code's comments used to quote.

Each row compares the form the code uses with the obvious alternative, by ``timeit`` (best of
5 repeats, µs per call). Run: ``PYTHONPATH=. python benchmarks/micro_choices.py``; the table it
printed is in ``benchmarks/README.md`` ("Code choices and their timings").
"""

from __future__ import annotations

import timeit

import numpy as np
from scipy.linalg.lapack import dgesdd

from wbc.solvers.kkt import split_constraint
from wbc.solvers.problem import SafetyProblem


def best_us(stmt, number: int = 2000) -> float:
    return min(timeit.repeat(stmt, number=number, repeat=5)) / number * 1e6


def main() -> None:
    rng = np.random.default_rng(0)
    rows = []
    for shape in ((3, 44), (6, 44)):
        A = rng.standard_normal(shape)
        rows.append(
            (
                f"SVD of a {shape[0]} × {shape[1]} matrix",
                "LAPACK dgesdd",
                best_us(lambda A=A: dgesdd(A, compute_uv=1, full_matrices=0)),
                "np.linalg.svd",
                best_us(lambda A=A: np.linalg.svd(A, full_matrices=False)),
            )
        )
    n, upstream = 7, np.arange(4)

    def mask() -> np.ndarray:
        down = np.ones(n, dtype=bool)
        down[upstream] = False
        return down

    rows.append(
        (
            "downstream joints (n = 7)",
            "boolean mask",
            best_us(mask),
            "np.setdiff1d",
            best_us(lambda: np.setdiff1d(np.arange(n), upstream)),
        )
    )
    J, Jstar = rng.standard_normal((6, 7)), rng.standard_normal((6, 7))
    Jstar[:, 4:] = 0.0
    v, vc = rng.standard_normal(6), rng.standard_normal(3)
    checked = SafetyProblem(J, v, Jstar, 4, (0, 1, 2), vc)
    S, _ = checked.contact_matrix()
    rows.append(
        (
            "SafetyProblem, Panda, one contact",
            "from ContactRows (the tick)",
            best_us(lambda: SafetyProblem(J, v, contacts=checked.contacts)),
            "from the four contact fields",
            best_us(lambda: SafetyProblem(J, v, Jstar, 4, (0, 1, 2), vc), number=500),
        )
    )
    rows.append(
        (
            "rank of the 3 × 7 contact rows",
            "SVD split (split_constraint)",
            best_us(lambda: split_constraint(S)),
            "",
            float("nan"),
        )
    )
    print("| what | form used | µs | alternative | µs |")
    print("|---|---|---|---|---|")
    for what, used, t_used, alt, t_alt in rows:
        alt_cell = f"{t_alt:.2f}" if alt else ""
        print(f"| {what} | {used} | {t_used:.2f} | {alt} | {alt_cell} |")


if __name__ == "__main__":
    main()
