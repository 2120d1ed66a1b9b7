"""Velocity processes of the obstacle (m/s), as small interchangeable objects.

A process turns uniforms in [0, 1) into velocities, so the same process serves a single
environment (drawing from its own ``numpy.random.Generator``) and the batched trainer (which
feeds every agent's uniforms from that agent's own stream). Two calls make an episode:

- ``episode_base(u, rows)``: the base velocity of the episodes starting in batch ``rows``
  (indices), drawn once at reset;
- ``step_velocity(base, u)``: the velocity during one second (one step), drawn every second,
  including the second before the first step that gives the first ``v_obs`` (docs/model.md §2.3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fql.model import checks


@dataclass(frozen=True)
class ConstantVelocity:
    """The obstacle moves at ``velocity`` m/s for the whole episode (scalar or one per row; on
    the walkway also one per row and obstacle, ``(n, m)``, docs/model.md §9.1)."""

    velocity: float | np.ndarray

    def __post_init__(self) -> None:
        what = "one velocity, one per episode (a 1-D array) or one per episode and obstacle (2-D)"
        v = checks.array(self.velocity, "velocity", low=0.0, unit="m/s", what=what)
        if v.ndim > 2:
            checks.fail("velocity", checks.shaped(v), what)

    def episode_base(self, u: np.ndarray, rows: np.ndarray) -> np.ndarray:
        v = np.asarray(self.velocity, dtype=float)
        return np.full(np.shape(u), float(v)) if v.ndim == 0 else v[rows]

    def step_velocity(self, base: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.asarray(base, dtype=float).copy()


@dataclass(frozen=True)
class UniformConstantVelocity:
    """A velocity drawn from U[low, high] m/s at reset, constant during the episode (training)."""

    low: float = 0.0
    high: float = 0.4

    def __post_init__(self) -> None:
        checks.velocity_bounds("low", "high", self.low, self.high)

    def episode_base(self, u: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return self.low + (self.high - self.low) * np.asarray(u, dtype=float)

    def step_velocity(self, base: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.asarray(base, dtype=float).copy()


@dataclass(frozen=True)
class NoisyVelocity:
    """Redrawn every second: ``v_k = base + U[-amplitude, amplitude]`` m/s (Table 3: 0.1, 0.1).

    ``amplitude`` must lie in [0, base] so that the obstacle never moves away (v_k >= 0).
    """

    base: float = 0.1
    amplitude: float = 0.1

    def __post_init__(self) -> None:
        base = checks.number(self.base, "base", 0.0, unit="m/s")
        if not (checks.is_real(self.amplitude) and np.isfinite(self.amplitude)
                and 0 <= self.amplitude <= base):
            checks.fail("amplitude", self.amplitude, f"a finite number in [0, base={base:g}] m/s")

    def episode_base(self, u: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return np.full(np.shape(u), float(self.base))

    def step_velocity(self, base: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.asarray(base, dtype=float) + self.amplitude * (2.0 * np.asarray(u, dtype=float) - 1.0)

    @property
    def largest_change(self) -> float:
        """The largest change of velocity from one step to any later one (m/s): every ``v_k``
        lies in ``[base - amplitude, base + amplitude]``, so ``|v_j - v_k| <= 2 amplitude``."""
        return 2.0 * float(self.amplitude)


@dataclass(frozen=True)
class NoisyUniformVelocity:
    """Training with noise: base ``~ U[low, high]`` m/s drawn at reset, then every second
    ``v_k = max(base + U[-amplitude, amplitude], 0)`` m/s (``FQLConfig.train_noise``)."""

    low: float = 0.0
    high: float = 0.4
    amplitude: float = 0.1

    def __post_init__(self) -> None:
        checks.velocity_bounds("low", "high", self.low, self.high)
        checks.number(self.amplitude, "amplitude", 0.0, unit="m/s")

    def episode_base(self, u: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return self.low + (self.high - self.low) * np.asarray(u, dtype=float)

    def step_velocity(self, base: np.ndarray, u: np.ndarray) -> np.ndarray:
        v = np.asarray(base, dtype=float) + self.amplitude * (2.0 * np.asarray(u, dtype=float) - 1.0)
        return np.maximum(v, 0.0)


@dataclass(frozen=True)
class UniformStepVelocity:
    """Training with a velocity redrawn every second from U[low, high] m/s
    (``FQLConfig.train_velocity = "step"``); the base drawn at reset is not used."""

    low: float = 0.0
    high: float = 0.4

    def __post_init__(self) -> None:
        checks.velocity_bounds("low", "high", self.low, self.high)

    def episode_base(self, u: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return self.low + (self.high - self.low) * np.asarray(u, dtype=float)

    def step_velocity(self, base: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.low + (self.high - self.low) * np.asarray(u, dtype=float)


@dataclass(frozen=True)
class ReplayVelocity:
    """Velocities given in advance, handed in place of the uniforms (learning during a test,
    docs/model.md §7.22): ``step_velocity(base, v)`` is ``v`` itself (m/s) and the base is
    unused."""

    def episode_base(self, u: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(u))

    def step_velocity(self, base: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.asarray(u, dtype=float).copy()


VelocityProcess = (ConstantVelocity | UniformConstantVelocity | NoisyVelocity | NoisyUniformVelocity
                   | UniformStepVelocity | ReplayVelocity)


def check_velocity(velocity: Any, name: str = "velocity") -> VelocityProcess:
    """``velocity`` if it is a velocity process (``episode_base`` and ``step_velocity``, as the
    classes above have), else ``ValueError`` (a number is not one: ``ConstantVelocity(v)``)."""
    if not (callable(getattr(velocity, "episode_base", None))
            and callable(getattr(velocity, "step_velocity", None))):
        checks.fail(name, velocity, "a velocity process of fql.model.velocity, e.g. "
                    "ConstantVelocity(0.2) for a constant 0.2 m/s, or UniformConstantVelocity(0.0, "
                    "0.4)")
    return velocity


def check_uniforms(uniforms: Any, n: int, max_steps: int, rows: str = "n") -> np.ndarray:
    """The uniforms of ``n`` episodes as a float array ``(n, >= max_steps + 1)`` (column 0 for
    the episode's base and the second before the first step, column ``k`` for step ``k``), or
    ``ValueError`` unless it has that shape and every value is in [0, 1] (``rows`` names ``n`` in
    the message)."""
    u = np.asarray(uniforms)
    if u.ndim != 2 or u.shape[0] != n or u.shape[1] < max_steps + 1:
        raise ValueError(f"uniforms has shape {u.shape}: allowed ({rows}={n}, >= max_steps + 1 = "
                         f"{max_steps + 1})")
    return checks.array(u, "uniforms", low=0.0, high=1.0,
                        what=f"uniforms, shape ({rows}={n}, >= {max_steps + 1})")


def training_velocity(low: float, high: float, noise: float = 0.0, per_step: bool = False
                      ) -> VelocityProcess:
    """The training process of a configuration: U[low, high] m/s drawn once per episode
    (``per_step`` False) with ``noise`` m/s redrawn around it every second, or redrawn from
    U[low, high] every second (``per_step``, no noise)."""
    if per_step:
        return UniformStepVelocity(low, high)
    if noise > 0:
        return NoisyUniformVelocity(low, high, noise)
    return UniformConstantVelocity(low, high)
