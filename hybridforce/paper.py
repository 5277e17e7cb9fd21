"""The paper's printed numbers, as data, with their source.

Carloni, Sanfelice, Teel, Melchiorri, "A Hybrid Control Strategy for Robust
Contact Detection and Force Regulation". Nothing here is used to compute a
result: these values are only printed beside the tool's own numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "TABLE_I",
    "TABLE_I_CONSTANTS",
    "WORKED_EXAMPLE",
    "TableRow",
    "is_worked_example",
    "table_row",
]

#: Section VII, "Nominal case": k_c = 10 N/mm, b_c = 0.3 N s/mm, f_c_d = 5 N,
#: k_f = 40, k_p = 2, k_d = 0.5, and the printed P_f = [a c; c b].
WORKED_EXAMPLE = {
    "k_c": 10.0,
    "b_c": 0.3,
    "f_c_d": 5.0,
    "k_f": 40.0,
    "k_p": 2.0,
    "k_d": 0.5,
    "a": 2.0,
    "b": 0.01,
    "c": 0.06,
    "gamma1_min": 0.0,
    "gamma1_max": 0.71,
    "x1_d_min": 0.79,
    "gamma2_min": 1.32,
    "gamma2_max": 2.64,
    "gamma1": 0.61,
    "gamma2": 1.98,
    "x1_d": 1.58,
    "x2_star": 4.4,
    "r_max": 0.18,
}


@dataclass(frozen=True)
class TableRow:
    """One printed row of Table I (b_c = 0.3 N s/mm, f_c_d = 5 N, k_p = 2, k_d = 0.5).

    ``k_f_printed`` is the column as printed; ``k_f`` is the value to use
    (40 for k_c = 10: the printed 16 is a misprint, docs/method.md §9).
    """

    k_c: float
    x1_d: float
    x2_star: float
    k_f_printed: float
    hcl: float
    disc: float

    @property
    def k_f(self) -> float:
        return 40.0 if self.k_c == 10.0 else self.k_f_printed


#: Table I, "Controller design parameters for variable k_c, fixed b_c".
TABLE_I: tuple[TableRow, ...] = (
    TableRow(1.0, 14.5581, 16.1757, 430.0, -4.526, -0.6),
    TableRow(5.0, 4.1208, 9.8115, 80.0, -4.13, -0.1),
    TableRow(10.0, 1.5843, 4.4007, 16.0, -2.44, -0.08),
    TableRow(20.0, 0.4530, 1.3727, 20.0, -0.83, -0.06),
    TableRow(50.0, 0.0736, 0.2360, 8.0, -0.32, -0.055),
    TableRow(100.0, 0.0182, 0.0596, 4.0, -0.11, -0.051),
    TableRow(200.0, 0.0045, 0.0149, 2.0, -0.05, -0.03),
    TableRow(500.0, 0.0007, 0.0024, 0.8, -0.03, -0.02),
)
TABLE_I_CONSTANTS = {"b_c": 0.3, "f_c_d": 5.0, "k_p": 2.0, "k_d": 0.5}


def table_row(k_c: float) -> TableRow | None:
    """The printed Table I row for this stiffness, or None.

    Parameters
    ----------
    k_c : float
        Contact stiffness (N/mm), compared exactly with the printed column.

    Returns
    -------
    TableRow or None
        The row, or None when Table I has no row for ``k_c``.
    """
    for row in TABLE_I:
        if row.k_c == k_c:
            return row
    return None


def is_worked_example(
    k_c: float, b_c: float, f_c_d: float, k_f: float, k_p: float, k_d: float
) -> bool:
    """True when these are the numbers of Section VII's worked example.

    Parameters
    ----------
    k_c, b_c : float
        Contact stiffness (N/mm) and damping (N s/mm).
    f_c_d : float
        Desired contact force (N).
    k_f, k_p, k_d : float
        Force gain, position gain (N/mm) and position damping (N s/mm).

    Returns
    -------
    bool
        True when all six equal the printed worked example exactly.
    """
    w = WORKED_EXAMPLE
    return (k_c, b_c, f_c_d, k_f, k_p, k_d) == (
        w["k_c"],
        w["b_c"],
        w["f_c_d"],
        w["k_f"],
        w["k_p"],
        w["k_d"],
    )
