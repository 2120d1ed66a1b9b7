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


@pytest.fixture
def blueprint_activations():
    """``blueprint_activations(path)``: the blueprint activation commands of the ``.rrd`` at
    ``path`` as the pinned rerun reads them (``rerun rrd print``; the SDK's reader does not
    return them): a list of ``(application id, blueprint store id, make_active,
    make_default)``."""
    import os
    import re
    import subprocess
    import sys
    from pathlib import Path

    rerun = Path(sys.executable).with_name("rerun")
    pattern = re.compile(r'BlueprintActivationCommand\(StoreId\(Blueprint, "([^"]*)", "([^"]*)"\), '
                         r"make_active: (true|false), make_default: (true|false)\)")

    def read(path) -> list[tuple[str, str, bool, bool]]:
        out = subprocess.run([str(rerun), "rrd", "print", str(path)], capture_output=True,
                             text=True, timeout=120, env=dict(os.environ, RERUN_ANALYTICS="false"),
                             check=True).stdout
        return [(app, store, active == "true", default == "true")
                for app, store, active, default in pattern.findall(out)]

    return read
