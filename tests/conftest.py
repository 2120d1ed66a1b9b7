"""Helpers shared by the test modules."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def random_tables():
    """``random_tables(cfg, n, seed=0)``: random greedy tables of ``cfg``, a candidate length
    per rule ``(n, rules)``, and with durations a candidate duration too ``(n, rules, 2)``."""

    def make(cfg, n: int, seed: int = 0) -> np.ndarray:
        rng = np.random.default_rng(seed)
        lengths = np.asarray(cfg.actions)[rng.integers(0, len(cfg.actions), (n, cfg.n_rules))]
        if not cfg.with_durations:
            return lengths
        t = np.asarray(cfg.durations)[rng.integers(0, len(cfg.durations), (n, cfg.n_rules))]
        return np.stack([lengths, t], axis=-1)

    return make
