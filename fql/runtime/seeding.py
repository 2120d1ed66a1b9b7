"""Every random stream of the project, derived from one root seed with ``SeedSequence``.

A stream is named by its purpose and keys, never by its position in a batch, so an agent's
stream (and so its q-table) does not depend on which other agents are trained beside it.
"""

from __future__ import annotations

import numpy as np

PURPOSES = {"train": 1, "random_velocity": 2, "trace": 3, "dp": 4, "baseline": 5,
            "test_ties": 6, "walkway": 7}


def size_key(size: float) -> int:
    """Obstacle size (m) as an integer key, in tenths of a millimetre."""
    return int(round(float(size) * 10_000))


def seed_sequence(root: int, purpose: str, *keys: int) -> np.random.SeedSequence:
    if purpose not in PURPOSES:
        raise ValueError(f"purpose={purpose!r} is invalid: allowed one of {sorted(PURPOSES)}")
    return np.random.SeedSequence(int(root), spawn_key=(PURPOSES[purpose], *map(int, keys)))


def generator(root: int, purpose: str, *keys: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(seed_sequence(root, purpose, *keys)))


def agent_generator(root: int, size: float, seed_index: int) -> np.random.Generator:
    """The training stream of the agent for obstacle ``size`` (m) and seed ``seed_index``."""
    return generator(root, "train", size_key(size), seed_index)


def table_generator(root: int, table: np.ndarray) -> np.random.Generator:
    """The stream of random test-time ties of one q-table (``FQLConfig.test_ties = "random"``):
    keyed by the first 8 bytes (little-endian) of the sha256 of the table's float64 bytes, so
    it belongs to the table whatever batch or protocol it is tested in."""
    import hashlib

    blob = np.ascontiguousarray(table, dtype=np.float64).tobytes()
    key = int.from_bytes(hashlib.sha256(blob).digest()[:8], "little")
    return generator(root, "test_ties", key)


class DrawBuffer:
    """Uniforms for agents stepping in lock-step: ``next()`` gives ``(k, n)``, column ``i``
    the next ``k`` draws of ``generators[i]``. Drawn ``block`` steps at a time; the block size
    changes no result (a generator's stream does not depend on how it is chunked)."""

    def __init__(self, generators: list[np.random.Generator], k: int, block: int = 512) -> None:
        if block < 1:
            raise ValueError(f"block={block!r} is invalid: allowed an integer >= 1")
        self.generators, self.k, self.block = generators, int(k), int(block)
        self._buf = np.empty((self.block, self.k, len(generators)))
        self._t = self.block

    def next(self) -> np.ndarray:
        """The next step's draws: a view, valid until the next call (copy it to keep it)."""
        if self._t == self.block:
            for i, g in enumerate(self.generators):
                self._buf[:, :, i] = g.random((self.block, self.k))
            self._t = 0
        self._t += 1
        return self._buf[self._t - 1]
