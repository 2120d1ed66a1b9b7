"""One frozen configuration for the learner and the paper's protocols.

The default instance is the paper preset (Sabourin et al. 2008, with the gaps filled by
docs/model.md §7).  Every field is validated in ``__post_init__``, before any work starts; an invalid
value raises ``ValueError`` naming the field, the value and the allowed range.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any, NoReturn

import numpy as np

# Physical limits of the model (docs/model.md §1), named once.
MAX_OBSTACLE_SIZE = 0.4  # m
STEP_MIN = 0.1  # m, shortest step the robot can make
STEP_MAX = 0.5  # m, longest step
PAPER_SIZES = (0.1, 0.2, 0.3, 0.4)  # m, Table 1
MAX_TRAIN_NOISE = 0.4  # m/s, widest training-velocity noise (the width of the velocity range)
EPS_READINGS = ("greedy", "explore")
V_OBS_MODES = ("previous", "current")
# optional learner fields added beyond the paper (defaults = the paper preset); learner_dict()
# lists them only when they differ from the default, so the paper preset's model keys stay put
EXTRA_LEARNER_DEFAULTS = {"p_greedy_final": None, "beta_final": None, "trace_lambda": 0.0,
                          "q_init": 0.0, "v_obs_mode": "previous", "train_noise": 0.0}


def _fail(name: str, value: Any, allowed: str) -> NoReturn:
    raise ValueError(f"{name}={value!r} is invalid: allowed {allowed}")


@dataclass(frozen=True)
class FQLConfig:
    """Learner, fuzzy partition and protocol parameters (units: metres, seconds).

    Fuzzy inference (docs/model.md §3): ``v_sets`` triangles over ``v_range`` (m/s), ``d_sets`` over
    ``d_range`` (m), strong partitions with shoulders at both ends.

    Learner (docs/model.md §4): candidate ``actions`` (m) of every rule, ``p_eps`` with its reading
    ``eps_reading`` ("greedy": ``p_eps`` is the probability of the rule's best action, the
    paper's reading; "explore": ``p_eps`` is the probability of a random action), learning rate
    ``beta`` and discount ``gamma`` (eq. 5); ``terminal_bootstrap`` keeps ``V(t+1)`` (eq. 6) at
    the end of an episode instead of 0.

    Protocols (docs/model.md §5): ``episodes`` per agent, training velocities ``U[train_v_low,
    train_v_high]`` (m/s), the start gap ``initial_distance`` (m), the step cap ``max_steps``,
    ``obstacle_sizes`` (m) and ``n_seeds`` agents per size, ``n_test_velocities`` evenly spaced
    over ``[test_v_low, test_v_high]`` (m/s), and the root ``seed`` every random stream is
    derived from.

    Optional changes beyond the paper (the defaults keep the paper preset bit-identical):
    ``p_greedy_final`` moves the probability of the greedy local action linearly from
    :attr:`p_greedy` (first episode) to this value (last episode); ``beta_final`` likewise for
    the learning rate; ``trace_lambda`` adds accumulating eligibility traces over the
    rule-action cells (eq. 7 generalised: ``e <- gamma lambda e + alpha_k`` on the chosen
    cells, ``q += dQ e``; 0 = the paper's one-step update); ``q_init`` is the initial value of
    every q-cell; ``v_obs_mode`` "previous" (docs/model.md §2.2: the distance covered in the previous
    second) or "current" (the velocity during the coming step); ``train_noise`` (m/s) redraws
    the training velocity every step as ``base + U[-train_noise, train_noise]`` (clipped at 0)
    around the episode's base velocity.
    """

    # fuzzy inference system
    v_sets: int = 6
    v_range: tuple[float, float] = (0.0, 0.4)
    d_sets: int = 11
    d_range: tuple[float, float] = (0.0, 2.5)
    # learner
    actions: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5)
    p_eps: float = 0.1
    eps_reading: str = "greedy"
    beta: float = 0.1
    gamma: float = 0.8
    terminal_bootstrap: bool = False
    # optional changes beyond the paper (see the class docstring)
    p_greedy_final: float | None = None
    beta_final: float | None = None
    trace_lambda: float = 0.0
    q_init: float = 0.0
    v_obs_mode: str = "previous"
    train_noise: float = 0.0
    # protocols
    episodes: int = 10_000
    train_v_low: float = 0.0
    train_v_high: float = 0.4
    initial_distance: float = 2.5
    max_steps: int = 100
    obstacle_sizes: tuple[float, ...] = PAPER_SIZES
    n_seeds: int = 30
    n_test_velocities: int = 1000
    test_v_low: float = 0.0
    test_v_high: float = 0.4
    seed: int = 0

    def __post_init__(self) -> None:
        # normalise sequences to tuples of floats so that the hash and equality are stable
        for name in ("v_range", "d_range", "actions", "obstacle_sizes"):
            val = getattr(self, name)
            try:
                if isinstance(val, (str, bytes)) or any(isinstance(x, (str, bytes, bool)) for x in val):
                    raise TypeError(name)
                tup = tuple(float(x) for x in val)
            except (TypeError, ValueError):
                _fail(name, val, "a sequence of numbers")
            object.__setattr__(self, name, tup)
        # ints given for float fields become floats (1 and 1.0: same config, same hash), numpy
        # scalars become Python numbers (so that the JSON of learner_dict() is the same)
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if f.type in ("float", "float | None") and isinstance(val, (int, np.integer, np.floating)) \
                    and not isinstance(val, bool):
                object.__setattr__(self, f.name, float(val))
            elif f.type == "int" and isinstance(val, np.integer):
                object.__setattr__(self, f.name, int(val))
        for name in ("v_sets", "d_sets", "episodes", "max_steps", "n_seeds",
                     "n_test_velocities", "seed"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int):
                _fail(name, val, "an integer")
        self._check_numbers()

    def _check_numbers(self) -> None:
        def finite(name: str, val: float) -> None:
            if not isinstance(val, (int, float)) or isinstance(val, bool) or not math.isfinite(val):
                _fail(name, val, "a finite number")

        for name in ("p_eps", "beta", "gamma", "train_v_low", "train_v_high",
                     "initial_distance", "test_v_low", "test_v_high"):
            finite(name, getattr(self, name))
        if self.v_sets < 2:
            _fail("v_sets", self.v_sets, "an integer >= 2")
        if self.d_sets < 2:
            _fail("d_sets", self.d_sets, "an integer >= 2")
        for name in ("v_range", "d_range"):
            lo_hi = getattr(self, name)
            if len(lo_hi) != 2 or not all(math.isfinite(x) for x in lo_hi) or lo_hi[0] < 0 \
                    or lo_hi[0] >= lo_hi[1]:
                _fail(name, lo_hi, "(low, high) with 0 <= low < high")
        if len(self.actions) < 1 or any(not (STEP_MIN <= a <= STEP_MAX) for a in self.actions):
            _fail("actions", self.actions, f"one or more step lengths in [{STEP_MIN}, {STEP_MAX}] m")
        if not 0.0 <= self.p_eps <= 1.0:
            _fail("p_eps", self.p_eps, "[0, 1]")
        if self.eps_reading not in EPS_READINGS:
            _fail("eps_reading", self.eps_reading, f"one of {EPS_READINGS}")
        if not 0.0 < self.beta <= 1.0:
            _fail("beta", self.beta, "(0, 1]")
        if not 0.0 <= self.gamma <= 1.0:
            _fail("gamma", self.gamma, "[0, 1]")
        if not isinstance(self.terminal_bootstrap, bool):
            _fail("terminal_bootstrap", self.terminal_bootstrap, "True or False")
        self._check_extras(finite)
        if self.episodes < 1:
            _fail("episodes", self.episodes, "an integer >= 1")
        check_velocity_bounds("train_v_low", "train_v_high", self.train_v_low, self.train_v_high)
        check_velocity_bounds("test_v_low", "test_v_high", self.test_v_low, self.test_v_high)
        if self.initial_distance <= 0:
            _fail("initial_distance", self.initial_distance, "> 0 m")
        if self.max_steps < 1:
            _fail("max_steps", self.max_steps, "an integer >= 1")
        if len(self.obstacle_sizes) < 1:
            _fail("obstacle_sizes", self.obstacle_sizes, "at least one size")
        for size in self.obstacle_sizes:
            check_obstacle_size(size, "obstacle_sizes")
        if self.n_seeds < 1:
            _fail("n_seeds", self.n_seeds, "an integer >= 1")
        if self.n_test_velocities < 1:
            _fail("n_test_velocities", self.n_test_velocities, "an integer >= 1")
        if self.seed < 0:
            _fail("seed", self.seed, "an integer >= 0")

    def _check_extras(self, finite) -> None:
        if self.p_greedy_final is not None:
            finite("p_greedy_final", self.p_greedy_final)
            if not 0.0 <= self.p_greedy_final <= 1.0:
                _fail("p_greedy_final", self.p_greedy_final, "None or [0, 1]")
        if self.beta_final is not None:
            finite("beta_final", self.beta_final)
            if not 0.0 < self.beta_final <= 1.0:
                _fail("beta_final", self.beta_final, "None or (0, 1]")
        for name in ("trace_lambda", "q_init", "train_noise"):
            finite(name, getattr(self, name))
        if not 0.0 <= self.trace_lambda <= 1.0:
            _fail("trace_lambda", self.trace_lambda, "[0, 1]")
        if self.v_obs_mode not in V_OBS_MODES:
            _fail("v_obs_mode", self.v_obs_mode, f"one of {V_OBS_MODES}")
        if not 0.0 <= self.train_noise <= MAX_TRAIN_NOISE:
            _fail("train_noise", self.train_noise, f"[0, {MAX_TRAIN_NOISE}] m/s")

    def p_greedy_at(self, episode: int | np.ndarray) -> float | np.ndarray:
        """Probability of the greedy local action in (0-based) ``episode`` (scalar or array):
        :attr:`p_greedy`, moved linearly to ``p_greedy_final`` over the training episodes."""
        return _schedule(self.p_greedy, self.p_greedy_final, episode, self.episodes)

    def beta_at(self, episode: int | np.ndarray) -> float | np.ndarray:
        """Learning rate in (0-based) ``episode``: ``beta``, moved linearly to ``beta_final``."""
        return _schedule(self.beta, self.beta_final, episode, self.episodes)

    # -- derived quantities -----------------------------------------------------------------
    @property
    def p_greedy(self) -> float:
        """Probability that a firing rule takes its best action during training."""
        return self.p_eps if self.eps_reading == "greedy" else 1.0 - self.p_eps

    @property
    def n_rules(self) -> int:
        """Number of fuzzy rules, one per pair of sets (66 in the paper preset)."""
        return self.v_sets * self.d_sets

    def replace(self, **changes: Any) -> FQLConfig:
        """A copy with some fields changed (validated like a new instance)."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ValueError(f"unknown configuration field(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Every field, tuples as lists (JSON-ready; :meth:`from_dict` reads it back)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FQLConfig:
        """The configuration of :meth:`to_dict`; unknown keys raise ``ValueError``."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown configuration field(s): {', '.join(unknown)}")
        return cls(**d)

    def learner_dict(self) -> dict[str, Any]:
        """The fields that change what one trained agent is (not the test protocol)."""
        keys = ("v_sets", "v_range", "d_sets", "d_range", "actions", "p_eps", "eps_reading",
                "beta", "gamma", "terminal_bootstrap", "episodes", "train_v_low",
                "train_v_high", "initial_distance", "max_steps", "seed")
        full = self.to_dict()
        out = {k: full[k] for k in keys}
        out.update({k: full[k] for k, default in EXTRA_LEARNER_DEFAULTS.items()
                    if full[k] != default})
        return out

    def learner_hash(self) -> str:
        """Short, stable hash of :meth:`learner_dict` (keys trained models on disk)."""
        blob = json.dumps(self.learner_dict(), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:12]


def _schedule(start: float, final: float | None, episode, episodes: int):
    """Linear move from ``start`` (episode 0) to ``final`` (episode ``episodes - 1``)."""
    if final is None:
        return start
    frac = np.minimum(1.0, np.asarray(episode, dtype=float) / max(episodes - 1, 1))
    return start + (final - start) * frac


def check_obstacle_size(size: float, name: str = "obstacle_size") -> float:
    """Return ``size`` as float, or raise if it is not in (0, 0.4] m."""
    if isinstance(size, bool) or not isinstance(size, (int, float)) or not math.isfinite(size) \
            or not 0.0 < size <= MAX_OBSTACLE_SIZE:
        _fail(name, size, f"(0, {MAX_OBSTACLE_SIZE}] m")
    return float(size)


def check_velocity_bounds(name_low: str, name_high: str, low: float, high: float) -> None:
    """Raise unless ``0 <= low <= high`` (m/s), both finite (a NaN fails every comparison)."""
    if not math.isfinite(low) or low < 0:
        _fail(name_low, low, "a finite number >= 0 m/s")
    if not math.isfinite(high) or high < low:
        _fail(name_high, high, f"a finite number >= {name_low}={low} m/s")


PAPER = FQLConfig()
