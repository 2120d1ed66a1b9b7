"""The footstep lattice of the walkway's planners (docs/model.md §9.5).

Steps of the lattice: a forward length in ``LENGTHS`` (the paper's 5 step lengths, 0.1 m apart)
and a lateral placement in ``fql.model.env.LATERALS`` (0.1 m apart): 25 footsteps. From the
start (feet at ``x = 0``, ``y = -/+ STANCE_WIDTH / 2``) every foot of a lattice walk stands on a
point ``(u X_UNIT, r Y_UNIT)`` with integers ``u >= 0`` and ``r`` odd: the right foot's ``r`` is
``1 mod 4`` and the left foot's ``3 mod 4``, since ``STANCE_WIDTH / 2 = 3 Y_UNIT`` and every
lateral offset ``STANCE_WIDTH + lateral`` is ``2 + 4 j`` units. No lattice foot ever stands on
a multiple of 0.05 m in ``y``, so the edges of obstacles of widths in 0.1 m steps centred on the
axis are never met exactly. Rows: index ``(r + 39) / 2`` in ``[0, ROWS)``, the right foot's even
and the left foot's odd.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

LENGTHS = (0.1, 0.2, 0.3, 0.4, 0.5)  # m, forward lengths of the lattice's steps
X_UNIT = Fraction(1, 10)  # m, the lattice's forward unit
Y_UNIT = Fraction(1, 40)  # m, the lattice's lateral unit (0.025 m)
ROWS = 40  # lateral rows r = -39, -37, ..., 39 (|y| <= 0.975 m, inside the 2 m walkway)
START_ROW = 21  # the left foot at y = +0.075 m (r = 3), the stance foot of the first step
LENGTH_UNITS = np.array([1, 2, 3, 4, 5], dtype=np.int64)  # LENGTHS in X_UNIT
ROW_OFFSETS = np.array([1, 3, 5, 7, 9], dtype=np.int64)  # STANCE_WIDTH + LATERALS, in rows
X_BITS = 64  # forward positions u in [0, 64) are held as the bits of one uint64


def row_y(row: int) -> Fraction:
    """The lateral position (m, exact) of row index ``row``."""
    return (2 * int(row) - 39) * Y_UNIT


def row_y_float(rows: np.ndarray) -> np.ndarray:
    """The lateral positions (m) of row indices, as floats."""
    return (2.0 * np.asarray(rows, dtype=float) - 39.0) / 40.0
