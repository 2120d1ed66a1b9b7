"""Takagi-Sugeno fuzzy inference: triangular strong partitions and rule strengths (eq. 2).

Any number of inputs and of sets per input. With strong partitions, an input vector lies in one
cell of the grid of centres and only the ``2**n_inputs`` rules at that cell's corners can fire;
:meth:`RuleBase.fire` returns those rules and their strengths, vectorised over a batch.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

SET_ENDS = ("shoulders", "triangles")  # the two end sets (docs/model.md §3.1, §7.19)


class StrongPartition:
    """Triangular sets on one input whose feet sit on the neighbours' centres.

    ``ends="shoulders"``: memberships sum to 1 everywhere; inputs outside ``[centres[0],
    centres[-1]]`` are clipped to the end centre, so the two end sets are shoulders.
    ``ends="triangles"``: the end sets are triangles too, their outer foot one spacing beyond
    the end centre; outside the centres only the end set has a membership, ``1 - (distance to
    the end centre) / (the end spacing)``, down to 0 (the memberships then sum to less than 1).
    """

    def __init__(self, centres: Sequence[float], ends: str = "shoulders") -> None:
        if ends not in SET_ENDS:
            raise ValueError(f"ends={ends!r} is invalid: allowed one of {SET_ENDS!r}")
        self.ends = ends
        c = np.asarray(centres, dtype=float)
        if c.ndim != 1 or c.size < 2:
            raise ValueError(f"centres={list(np.ravel(c))} is invalid: allowed >= 2 centres")
        if not np.all(np.isfinite(c)) or np.any(np.diff(c) <= 0):
            raise ValueError(f"centres={c.tolist()} is invalid: allowed strictly increasing")
        self.centres = c
        steps = np.diff(c)
        self._uniform = bool(np.allclose(steps, steps[0], rtol=1e-12, atol=0.0))
        self._low, self._inv_width = float(c[0]), float((c.size - 1) / (c[-1] - c[0]))

    @classmethod
    def uniform(cls, low: float, high: float, n_sets: int, ends: str = "shoulders"
                ) -> StrongPartition:
        """``n_sets`` centres equally spaced over ``[low, high]``."""
        if n_sets < 2:
            raise ValueError(f"n_sets={n_sets!r} is invalid: allowed an integer >= 2")
        return cls(np.linspace(low, high, n_sets), ends)

    @classmethod
    def quadratic(cls, low: float, high: float, n_sets: int, ends: str = "shoulders"
                  ) -> StrongPartition:
        """``n_sets`` centres ``low + (high - low) (i / (n_sets - 1))**2``, ``i = 0..n_sets-1``:
        dense near ``low``, sparse near ``high``."""
        if n_sets < 2:
            raise ValueError(f"n_sets={n_sets!r} is invalid: allowed an integer >= 2")
        return cls(low + (high - low) * (np.arange(n_sets) / (n_sets - 1)) ** 2, ends)

    def end_scale(self, x: np.ndarray) -> np.ndarray:
        """Factor on both memberships of :meth:`bracket` (1 with shoulders, and inside the
        centres): the end triangles' fall-off outside them, ``max(1 - d / spacing, 0)``."""
        x = np.asarray(x, dtype=float)
        if self.ends == "shoulders":
            return np.ones_like(x)
        c = self.centres
        below = np.maximum(1.0 - (c[0] - x) / (c[1] - c[0]), 0.0)
        above = np.maximum(1.0 - (x - c[-1]) / (c[-1] - c[-2]), 0.0)
        return np.where(x < c[0], below, np.where(x > c[-1], above, 1.0))

    @property
    def n_sets(self) -> int:
        return self.centres.size

    def bracket(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower set index ``i`` and weight ``w`` with ``mu_i = 1 - w``, ``mu_{i+1} = w``."""
        c = self.centres
        if self._uniform:  # fast path: position in units of the spacing
            p = np.minimum(np.maximum((x - self._low) * self._inv_width, 0.0), c.size - 1.0)
            i = np.minimum(p.astype(np.int64), c.size - 2)
            return i, p - i
        xc = np.clip(np.asarray(x, dtype=float), c[0], c[-1])
        i = np.clip(np.searchsorted(c, xc, side="right") - 1, 0, c.size - 2)
        w = (xc - c[i]) / (c[i + 1] - c[i])
        return i, w

    def memberships(self, x: np.ndarray) -> np.ndarray:
        """Dense memberships, shape ``x.shape + (n_sets,)``."""
        x = np.asarray(x, dtype=float)
        i, w = self.bracket(x)
        mu = np.zeros(x.shape + (self.n_sets,))
        np.put_along_axis(mu, i[..., None], (1.0 - w)[..., None], axis=-1)
        np.put_along_axis(mu, (i + 1)[..., None], w[..., None], axis=-1)
        return mu * self.end_scale(x)[..., None] if self.ends == "triangles" else mu


class RuleBase:
    """One rule per combination of sets; rule index is row-major (first input slowest)."""

    def __init__(self, partitions: Sequence[StrongPartition]) -> None:
        if len(partitions) < 1:
            raise ValueError("partitions is empty: allowed one or more inputs")
        self.partitions = tuple(partitions)
        self.shape = tuple(p.n_sets for p in self.partitions)
        self.n_rules = int(np.prod(self.shape))
        self.n_inputs = len(self.partitions)
        self.n_firing = 2 ** self.n_inputs
        strides = np.cumprod((1,) + self.shape[:0:-1])[::-1].astype(np.int64)
        self._strides = strides
        # corner c takes the upper set of input j when bit (n_inputs-1-j) of c is set, so the
        # corners come out in ascending rule index
        bits = np.array([[(c >> (self.n_inputs - 1 - j)) & 1 for j in range(self.n_inputs)]
                         for c in range(self.n_firing)], dtype=np.int64)
        self._corner_offset = bits @ strides

    def fire(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Firing rules and strengths for states ``x`` of shape ``(batch, n_inputs)``.

        Returns ``rules`` (int, ``(batch, 2**n_inputs)``, ascending) and ``alpha`` (eq. 2:
        product of the inputs' memberships, same shape, summing to 1 along the last axis).
        """
        x = np.asarray(x, dtype=float)
        rules, alpha = self.fire_columns(*(x[:, j] for j in range(self.n_inputs)))
        return rules.T, alpha.T

    def fire_columns(self, *columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`fire` with one 1-D array per input, results corner-major ``(2**n_inputs, batch)``."""
        if len(columns) != self.n_inputs:
            raise ValueError(f"columns has {len(columns)} arrays: allowed one per input ({self.n_inputs})")
        base, alpha = 0, None
        for j, p in enumerate(self.partitions):
            i, w = p.bracket(columns[j])
            base = base + i * self._strides[j]
            m = np.empty((2, w.size))
            np.subtract(1.0, w, out=m[0])
            m[1] = w
            if p.ends == "triangles":
                m *= p.end_scale(columns[j])[None, :]
            alpha = m if alpha is None else (alpha[:, None, :] * m[None, :, :]).reshape(-1, w.size)
        return base[None, :] + self._corner_offset[:, None], alpha

    def strengths(self, x: np.ndarray) -> np.ndarray:
        """Dense rule strengths ``(batch, n_rules)`` (eq. 2)."""
        rules, alpha = self.fire(x)
        out = np.zeros((rules.shape[0], self.n_rules))
        np.put_along_axis(out, rules, alpha, axis=1)
        return out


D_CENTRES = ("even", "dense")  # spacing of the distance centres (docs/model.md §3.1, §7.6)


def paper_rule_base(v_sets: int = 6, v_range: tuple[float, float] = (0.0, 0.4),
                    d_sets: int = 11, d_range: tuple[float, float] = (0.0, 2.5),
                    d_centres: str = "even", set_ends: str = "shoulders") -> RuleBase:
    """The paper's two inputs in rule order ``(v_obs, d_obs)``: rule ``k = i_v * d_sets + i_d``.

    ``d_centres`` "even": the distance centres equally spaced over ``d_range``; "dense":
    :meth:`StrongPartition.quadratic` (denser near the obstacle). ``set_ends``: the end sets
    of both inputs (:class:`StrongPartition`)."""
    if d_centres not in D_CENTRES:
        raise ValueError(f"d_centres={d_centres!r} is invalid: allowed one of {D_CENTRES!r}")
    d_part = (StrongPartition.uniform if d_centres == "even" else StrongPartition.quadratic)
    return RuleBase([StrongPartition.uniform(*v_range, v_sets, set_ends),
                     d_part(*d_range, d_sets, set_ends)])
