"""Numbers the thesis publishes, for side-by-side reports (chapter 5).

Tables 5.1-5.3: final performance (mean discounted return of eq. 5.1, +- its interval) of
CTCO after 400 task-minutes, 30 seeds, for beta_h x N_RBF at F = 50, 100, 250, 500 Hz. The
tables do not say what their +- is; the captions of Figures 5.3, 5.4 and 5.6 call theirs a
95% confidence interval, and the reports read the tables' +- the same way.
"""

from __future__ import annotations

FREQUENCIES = (50.0, 100.0, 250.0, 500.0)

_TABLES = {
    "point_mass": """
0.0 1 1.08 +- 0.07 1.06 +- 0.07 1.06 +- 0.07 1.04 +- 0.08
0.0 2 1.04 +- 0.08 1.02 +- 0.07 1.00 +- 0.08 1.01 +- 0.08
0.0 3 1.01 +- 0.08 0.98 +- 0.08 0.95 +- 0.10 0.99 +- 0.09
0.005 1 1.12 +- 0.07 1.11 +- 0.07 1.11 +- 0.07 1.11 +- 0.07
0.005 2 1.08 +- 0.07 1.05 +- 0.08 1.06 +- 0.07 1.07 +- 0.07
0.005 3 1.04 +- 0.08 1.05 +- 0.08 1.02 +- 0.08 1.00 +- 0.10
0.01 1 1.13 +- 0.07 1.12 +- 0.07 1.12 +- 0.07 1.12 +- 0.07
0.01 2 1.11 +- 0.07 1.10 +- 0.07 1.08 +- 0.07 1.06 +- 0.08
0.01 3 1.09 +- 0.07 1.07 +- 0.07 1.06 +- 0.07 1.04 +- 0.08
""",
    "cheetah": """
0.0 1 0.85 +- 0.03 0.86 +- 0.03 0.87 +- 0.02 0.86 +- 0.03
0.0 2 0.89 +- 0.03 0.88 +- 0.02 0.89 +- 0.02 0.88 +- 0.02
0.0 3 0.92 +- 0.02 0.92 +- 0.02 0.89 +- 0.02 0.86 +- 0.03
0.005 1 0.67 +- 0.03 0.64 +- 0.05 0.67 +- 0.04 0.65 +- 0.03
0.005 2 0.65 +- 0.04 0.68 +- 0.04 0.68 +- 0.06 0.64 +- 0.06
0.005 3 0.81 +- 0.03 0.80 +- 0.03 0.79 +- 0.02 0.74 +- 0.07
0.01 1 0.58 +- 0.02 0.58 +- 0.02 0.58 +- 0.02 0.58 +- 0.02
0.01 2 0.59 +- 0.04 0.61 +- 0.03 0.64 +- 0.03 0.57 +- 0.03
0.01 3 0.70 +- 0.04 0.70 +- 0.04 0.68 +- 0.06 0.68 +- 0.05
""",
    "ball_in_cup": """
0.0 1 1.70 +- 0.12 1.75 +- 0.11 1.82 +- 0.09 1.76 +- 0.10
0.0 2 1.83 +- 0.08 1.85 +- 0.08 1.84 +- 0.08 1.86 +- 0.08
0.0 3 1.84 +- 0.08 1.85 +- 0.08 1.86 +- 0.08 1.83 +- 0.09
0.005 1 1.73 +- 0.11 1.67 +- 0.13 1.74 +- 0.09 1.75 +- 0.10
0.005 2 1.81 +- 0.08 1.82 +- 0.08 1.82 +- 0.08 1.82 +- 0.09
0.005 3 1.80 +- 0.08 1.85 +- 0.08 1.84 +- 0.07 1.79 +- 0.11
0.01 1 1.69 +- 0.12 1.66 +- 0.11 1.70 +- 0.10 1.68 +- 0.13
0.01 2 1.75 +- 0.09 1.80 +- 0.09 1.78 +- 0.08 1.74 +- 0.09
0.01 3 1.76 +- 0.10 1.77 +- 0.08 1.78 +- 0.10 1.78 +- 0.09
""",
}


def _parse(text: str) -> dict[tuple[float, int, float], tuple[float, float]]:
    cells = {}
    for line in text.strip().splitlines():
        beta_h, n_rbf, *values = line.replace("+-", " ").split()
        for hz, mean, ci in zip(FREQUENCIES, values[0::2], values[1::2], strict=True):
            cells[(float(beta_h), int(n_rbf), hz)] = (float(mean), float(ci))
    return cells


SENSITIVITY_TABLES = {task: _parse(text) for task, text in _TABLES.items()}
"""``SENSITIVITY_TABLES[task][(beta_h, n_rbf, hz)] = (mean, 95% half-width)``."""

TABLE_NUMBERS = {"point_mass": "5.1", "cheetah": "5.2", "ball_in_cup": "5.3"}
