"""Which reading of the paper reproduces the paper? A screened search over the open choices
(docs/model.md §7), and the report text behind notebook ``13_which_reading``.

The paper leaves twelve choices open that are configuration fields with two readings each
(:data:`FACTORS`; the first reading is today's preset). Together they span ``2**12`` readings of
the paper. The search:

- **target**: six published numbers (:data:`TARGETS`): Table 1's success rate at the four sizes,
  the success rate above 0.12 m/s at 0.2 m (Figure 3: none) and the random-velocity rate (about
  85 %); the step sequences of Tables 2 and 3 are compared by shape (:func:`has_paper_shape`);
- **distance** (:func:`summarize_readings`): ``rms``, the root mean square over the six numbers
  of our mean over seeds minus the paper's value (percentage points), and per number whether the
  paper's value lies inside our 5-95 % range over seeds (``inside``, counted 0-6);
- **design** (:func:`design`): a ``2**(12-4)`` fractional factorial of resolution VI, 256
  readings, from the fixed :data:`GENERATORS`; main effects and two-factor interactions are
  estimated free of each other (:func:`effects`);
- **screening** (:func:`screen`): every reading trained and tested with a few seeds (through
  the model store when given one: a rerun loads the agents);
- **confirmation** (:func:`confirm`): the best readings by screening ``rms`` plus today's
  preset, retrained on fresh seeds under another root seed, through the model store;
- **verdict** (:func:`verdict`): text computed from the tables.

Each reading is a :class:`fql.studies.variants.Variant` (its field changes), tested with
:func:`fql.studies.variants.agent_rates`, the machinery of notebook ``10_open_choices`` (which
changes one choice at a time). Success rates in %, distances in percentage points.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from fql.model import checks
from fql.model.config import FQLConfig
from fql.model.protocols import TrainedAgents, evaluate_agents, test_velocities, train_agents
from fql.model.train import progress_bar
from fql.runtime import progress as reporting
from fql.runtime.parallel import (
    check_settings,
    default_executor,
    executor_workers,
    run_chunks,
    split,
)
from fql.storage.paths import Paths
from fql.storage.store import load_or_train
from fql.studies import experiments as ex
from fql.studies import paper as pp
from fql.studies.variants import ABOVE, RANDOM, Variant, agent_rates, train_or_load

# ---- the space: twelve open choices, two readings each ---------------------------------------


@dataclass(frozen=True)
class Factor:
    """One open choice: ``field`` of :class:`FQLConfig` and its two ``values`` (today's preset
    first); ``letter`` names it in the design, ``readings`` describes both values, ``section``
    is the paragraph of docs/model.md §7 that discusses it."""

    letter: str
    field: str
    values: tuple[Any, Any]
    readings: tuple[str, str]
    section: str

    def available(self, base: FQLConfig) -> bool:
        """Whether both values are accepted by :class:`FQLConfig` (the field exists)."""
        try:
            for v in self.values:
                base.replace(**{self.field: v})
        except ValueError:
            return False
        return True


FACTORS: tuple[Factor, ...] = (
    Factor("A", "v_obs_mode", ("previous", "gap"),
           ("the obstacle's own displacement in the last second",
            "the change of d_obs over the last step (\"computed from the distance covered during "
            "1s\", the robot's step included)"), "§7.5"),
    Factor("B", "d_obs_side", ("near", "far"),
           ("front foot to the obstacle's near side", "front foot to its far side"), "§7.17"),
    Factor("C", "band_at", ("after", "before"),
           ("eq. (8)'s band on the gap after the step", "on the gap before the step"), "§7.18"),
    Factor("D", "eps_reading", ("greedy", "explore"),
           ("P_eps = probability of the greedy choice", "P_eps = probability of exploring"),
           "§7.7"),
    Factor("E", "terminal_bootstrap", (False, True),
           ("V(t+1) = 0 when an episode ends", "eq. (6) on the state reached"), "§7.9"),
    Factor("F", "d_range", ((0.0, 2.5), (0.0, 3.0)),
           ("distance sets over [0, 2.5] m", "over [0, 3.0] m"), "§7.6"),
    Factor("G", "d_centres", ("even", "dense"),
           ("distance centres evenly spaced", "denser near the obstacle"), "§7.6"),
    Factor("H", "set_ends", ("shoulders", "triangles"),
           ("end sets are shoulders", "end sets are triangles too (\"triangular membership "
            "functions\")"), "§7.6"),
    Factor("I", "test_ties", ("first", "random"),
           ("first best action at test time", "uniform among the tied best"), "§7.8"),
    Factor("J", "q_init", (0.0, 2.0),
           ("q starts at 0", "q starts at the success reward, 2 (optimistic)"), "§7.15"),
    Factor("K", "train_velocity", ("episode", "step"),
           ("training velocity drawn once per episode", "redrawn from U[0, 0.4] m/s every step "
            "(\"the velocity of the obstacle may be modified\")"), "§7.12"),
    Factor("L", "v_obs_start", ("moving", "zero"),
           ("one second of motion before the first step", "v_obs = 0 before the first step"),
           "§7.5"),
)
LETTERS = "".join(f.letter for f in FACTORS)

# ---- the design: 2^(12-4), resolution VI -----------------------------------------------------
BASE = "ABCDEFGH"  # a full 2^8 factorial in these
GENERATORS = {"I": "ABCDE", "J": "ABCFG", "K": "ABDFH", "L": "ACEGH"}  # I = ABCDE, ...
"""Each generated factor is the product of the ±1 columns of its word. Every word of the
defining relation has at least 6 letters (resolution VI), and every generator word has an odd
number of base letters, so the run with every base factor at its preset reading (-1) has the
generated ones at -1 too: today's preset is one of the screened readings."""


def design(generators: dict[str, str] | None = None, base: str = BASE) -> np.ndarray:
    """The fractional factorial, ``(2**len(base), len(base) + len(generators))`` of ±1 (-1 = the
    preset reading), columns in letter order (base letters, then the generated ones). Run ``r``
    has base factor ``j`` at +1 exactly when bit ``j`` of ``r`` is set (run 0: all -1)."""
    gens = GENERATORS if generators is None else generators
    runs = np.arange(2 ** len(base))
    cols = {b: np.where((runs >> j) & 1, 1, -1) for j, b in enumerate(base)}
    for letter, word in gens.items():
        cols[letter] = np.prod([cols[b] for b in word], axis=0)
    return np.column_stack([cols[c] for c in sorted(cols)]).astype(np.int64)


def defining_words(generators: dict[str, str] | None = None) -> list[str]:
    """Every word of the defining relation (``2**k - 1`` products of the generator words
    ``letter + word``), as sorted letter strings."""
    gens = GENERATORS if generators is None else generators
    words = [set(w) | {g} for g, w in gens.items()]
    out = []
    for r in range(1, len(words) + 1):
        for combo in itertools.combinations(words, r):
            sym: set[str] = set()
            for w in combo:
                sym ^= w
            out.append("".join(sorted(sym)))
    return sorted(out, key=lambda w: (len(w), w))


def resolution(generators: dict[str, str] | None = None) -> int:
    """The design's resolution: the length of the shortest word of the defining relation."""
    return min(len(w) for w in defining_words(generators))


def roman(n: int) -> str:
    """``n`` (1-39) in Roman numerals, as resolutions are written (``6`` -> ``"VI"``)."""
    n = checks.integer(n, "n", 1, 39)
    out = ""
    for value, sym in ((10, "X"), (9, "IX"), (5, "V"), (4, "IV"), (1, "I")):
        while n >= value:
            out, n = out + sym, n - value
    return out


def terms(letters: str = LETTERS) -> list[str]:
    """The effects estimated: the main effects (``"A"``) and two-factor interactions
    (``"AB"``), in that order."""
    return list(letters) + ["".join(p) for p in itertools.combinations(letters, 2)]


def term_column(x: np.ndarray, term: str, letters: str = LETTERS) -> np.ndarray:
    """The ±1 contrast column of ``term`` (the product of its letters' columns of ``x``)."""
    return np.prod([x[:, letters.index(c)] for c in term], axis=0)


# ---- the readings ------------------------------------------------------------------------
def reading_name(run: int) -> str:
    return f"R{run:03d}"


def reading_label(row: np.ndarray, letters: str = LETTERS) -> str:
    """The letters whose second reading a design row takes (``"preset"`` if none)."""
    on = [c for c, x in zip(letters, row, strict=True) if x > 0]
    return " ".join(on) if on else "preset"


def reading_variants(x: np.ndarray, base: FQLConfig, factors: Sequence[Factor] = FACTORS
                     ) -> list[Variant]:
    """One :class:`Variant` per design row: the second reading of every factor at +1 whose field
    ``base`` accepts (an unavailable factor stays at the preset: see :func:`unavailable`)."""
    ok = [f.available(base) for f in factors]
    out = []
    for run, row in enumerate(x):
        changes = {f.field: f.values[1] for f, on, a in zip(factors, row, ok, strict=True)
                   if on > 0 and a}
        out.append(Variant(reading_name(run), reading_label(row), changes))
    return out


def unavailable(base: FQLConfig, factors: Sequence[Factor] = FACTORS) -> list[Factor]:
    """The planned factors :class:`FQLConfig` does not (yet) accept."""
    return [f for f in factors if not f.available(base)]


def factor_table(base: FQLConfig, factors: Sequence[Factor] = FACTORS) -> pd.DataFrame:
    """The space, for reading: letter, field, both readings and values, where discussed and
    whether the field exists."""
    return pd.DataFrame([{"letter": f.letter, "field": f.field,
                          "first reading (today's preset)": f"{_fmt(f.values[0])}: {f.readings[0]}",
                          "second reading": f"{_fmt(f.values[1])}: {f.readings[1]}",
                          "docs/model.md": f.section,
                          "available": "yes" if f.available(base) else "no"} for f in factors])


def _fmt(v: Any) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(f"{x:g}" for x in v) + "]"
    if isinstance(v, str):
        return f'"{v}"'
    return f"{v:g}" if isinstance(v, float) else str(v)


# ---- the target and the distance ---------------------------------------------------------
TARGETS: dict[str, float] = {
    **{f"table1_{s:g}": float(v) for s, v in pp.TABLE1_SUCCESS.items()},
    f"figure3_above_{pp.FIGURE3_THRESHOLD:g}": 0.0,
    RANDOM: float(pp.RANDOM_SUCCESS),
}
"""The six published numbers (%): Table 1 per size, Figure 3's claim as a rate (no success above
0.12 m/s at 0.2 m: 0 %) and the random-velocity rate (about 85 %)."""
NUMBER_LABELS: dict[str, str] = {
    **{f"table1_{s:g}": f"Table 1, L = {s:g} m" for s in pp.TABLE1_SUCCESS},
    f"figure3_above_{pp.FIGURE3_THRESHOLD:g}":
        f"Figure 3: success above {pp.FIGURE3_THRESHOLD:g} m/s, L = {pp.FIGURE3_SIZE:g} m",
    RANDOM: f"random velocity, L = {pp.TABLE3_SIZE:g} m",
}
NUMBERS = tuple(TARGETS)
RANGE = (5.0, 95.0)  # %: the seed range the paper's value must lie in


def per_seed_numbers(agents: TrainedAgents, n_trials: int) -> dict[str, np.ndarray]:
    """The six numbers of :data:`TARGETS` per seed (%), from one constant-velocity sweep and
    ``n_trials`` random-velocity trials (:func:`fql.studies.variants.agent_rates`)."""
    rates = agent_rates(agents, n_trials, above=(pp.FIGURE3_SIZE, pp.FIGURE3_THRESHOLD))
    out = {f"table1_{s:g}": rates[float(s)] for s in pp.TABLE1_SUCCESS}
    out[NUMBERS[4]] = rates[ABOVE]
    out[RANDOM] = rates[RANDOM]
    return out


def seed_range(values: np.ndarray, q: tuple[float, float] = RANGE) -> tuple[float, float]:
    """The ``q`` percentiles (linear interpolation) of the per-seed values."""
    lo, hi = np.percentile(np.asarray(values, dtype=float), q)
    return float(lo), float(hi)


def rms_gap(means: dict[str, float], targets: dict[str, float] = TARGETS) -> float:
    """Root mean square of ``means[n] - targets[n]`` over the numbers of ``targets`` (pp)."""
    d = np.array([float(means[n]) - float(t) for n, t in targets.items()])
    return float(np.sqrt(np.mean(d ** 2)))


def summarize_readings(seeds: pd.DataFrame, targets: dict[str, float] = TARGETS,
                       q: tuple[float, float] = RANGE) -> pd.DataFrame:
    """One row per ``reading`` of the long per-seed table ``seeds`` (columns ``reading``,
    ``seed`` and the numbers of ``targets``), in first-appearance order: ``n`` (seeds), per
    number its mean, ``<n> low`` and ``<n> high`` (the ``q`` percentiles over seeds) and
    ``<n> inside`` (the paper's value within them, ends included), then ``rms`` (pp) and
    ``inside`` (how many numbers are inside)."""
    rows = []
    for name, g in seeds.groupby("reading", sort=False):
        row: dict[str, Any] = {"reading": name, "n": int(len(g))}
        means = {}
        count = 0
        for n, t in targets.items():
            x = g[n].to_numpy(dtype=float)
            lo, hi = seed_range(x, q)
            means[n] = float(x.mean())
            inside = bool(lo <= t <= hi)
            count += inside
            row.update({n: means[n], f"{n} low": lo, f"{n} high": hi, f"{n} inside": inside})
        row["rms"] = rms_gap(means, targets)
        row["inside"] = int(count)
        rows.append(row)
    return pd.DataFrame(rows)


# ---- screening ---------------------------------------------------------------------------
def _screen_chunk(configs: list[FQLConfig], names: list[str], n_trials: int,
                  paths: Paths | None = None) -> list[pd.DataFrame]:
    """Train (in this process; with ``paths``, through the model store) and test each
    configuration: per-seed numbers. The training runs do not report to the runner's progress
    file (the screening's bar does)."""
    out = []
    with reporting.silenced():
        for name, cfg in zip(names, configs, strict=True):
            if paths is None:
                agents = train_agents(cfg, progress=False, executor=None)
            else:
                agents = load_or_train(cfg, paths, progress=False, executor=None)
            nums = per_seed_numbers(agents, n_trials)
            out.append(pd.DataFrame({"reading": name, "seed": agents.seeds.astype(int), **nums}))
    return out


def screen(variants: Sequence[Variant], base: FQLConfig, n_trials: int,
           progress: bool | None = None, paths: Paths | None = None) -> pd.DataFrame:
    """Every reading ``variant.apply(base)`` trained (``base.obstacle_sizes x base.n_seeds``
    agents; with ``paths``, kept in the model store and loaded when the notebook reruns) and
    tested: the long per-seed table (``reading``, ``seed``, the six numbers of :data:`TARGETS`,
    %). Readings run in parallel on :func:`fql.runtime.parallel.default_executor`; the result
    does not depend on it."""
    checks.positive_int(n_trials, "n_trials")
    configs = [v.apply(base) for v in variants]  # validates every reading before any work
    names = [v.name for v in variants]
    check_settings()  # before any work, one reading too
    executor = default_executor() if len(configs) > 1 else None
    chunks = split(len(configs), executor_workers(executor))
    per_reading = len(base.obstacle_sizes) * base.n_seeds * base.episodes
    bar = progress_bar(len(configs) * per_reading, progress, "screening")

    def args_of(c: range) -> tuple:
        return configs[c.start:c.stop], names[c.start:c.stop], n_trials, paths

    def done(c: range) -> None:
        if bar is not None:
            bar.update(len(c) * per_reading)

    try:
        parts = run_chunks(_screen_chunk, chunks, args_of, executor, done)
    finally:
        if bar is not None:
            bar.close()
    return pd.concat([df for part in parts for df in part], ignore_index=True)


def screening_table(summary: pd.DataFrame, variants: Sequence[Variant], x: np.ndarray,
                    letters: str = LETTERS) -> pd.DataFrame:
    """The screening for reading: one row per reading sorted by ``rms`` (ties: design order),
    with its rank, the letters at their second reading, the ±1 design columns, the six means,
    ``rms`` and ``inside``."""
    by = {v.name: v for v in variants}
    out = summary[["reading"]].copy()
    out["second readings"] = [by[r].label for r in summary["reading"]]
    for j, c in enumerate(letters):
        out[c] = x[:, j]
    for n in NUMBERS:
        out[n] = summary[n]
    out["rms"] = summary["rms"]
    out["inside"] = summary["inside"]
    out = out.sort_values(["rms", "reading"], kind="stable").reset_index(drop=True)
    out.insert(0, "rank", np.arange(1, len(out) + 1))
    return out


def number_ranges(summary: pd.DataFrame, targets: dict[str, float] = TARGETS) -> pd.DataFrame:
    """Per number, over every screened reading: the paper's value, the lowest and highest mean,
    the lowest and highest per-reading 5 % and 95 % bounds, and how many readings' seed ranges
    contain the paper's value (``readings inside``)."""
    rows = []
    for n, t in targets.items():
        rows.append({"number": n, "what": NUMBER_LABELS.get(n, n), "paper": float(t),
                     "lowest mean": float(summary[n].min()), "highest mean": float(summary[n].max()),
                     "lowest 5%": float(summary[f"{n} low"].min()),
                     "highest 95%": float(summary[f"{n} high"].max()),
                     "readings inside": int(summary[f"{n} inside"].sum()),
                     "readings": int(len(summary))})
    return pd.DataFrame(rows)


# ---- effects -----------------------------------------------------------------------------
def effects(x: np.ndarray, response: pd.DataFrame, columns: Sequence[str],
            letters: str = LETTERS, available: str | None = None) -> pd.DataFrame:
    """Main effects and two-factor interactions of the design ``x`` (±1, one row per run, in
    the order of ``response``'s rows) on each response column: the mean where the term's
    contrast is +1 minus the mean where it is -1 (for a main effect: second reading minus
    preset; twice the half-difference coefficient of a ±1 regression). Terms with a letter not
    in ``available`` (factors that could not be varied) are NaN. Long format: ``response``,
    ``term``, ``kind`` ("main" or "interaction"), ``effect``."""
    x = np.asarray(x)
    if x.shape != (len(response), len(letters)):
        raise ValueError(f"x has shape {x.shape}: allowed ({len(response)}, {len(letters)}), one "
                         "row per response row and one column per letter")
    avail = set(letters if available is None else available)
    rows = []
    for col in columns:
        y = response[col].to_numpy(dtype=float)
        for t in terms(letters):
            c = term_column(x, t, letters)
            e = float(y[c > 0].mean() - y[c < 0].mean()) if set(t) <= avail else math.nan
            rows.append({"response": col, "term": t, "kind": "main" if len(t) == 1 else "interaction",
                         "effect": e})
    return pd.DataFrame(rows)


def largest_interactions(eff: pd.DataFrame, response: str = "rms", n: int = 10) -> pd.DataFrame:
    """The ``n`` two-factor interactions of largest absolute effect on ``response``."""
    g = eff[(eff["response"] == response) & (eff["kind"] == "interaction")].dropna(subset=["effect"])
    order = g["effect"].abs().sort_values(ascending=False, kind="stable").index
    return g.loc[order].head(n).reset_index(drop=True)


def effects_text(eff: pd.DataFrame, n_main: int = 3, n_interactions: int = 3) -> str:
    """The largest effects on ``rms``, as a sentence: the ``n_main`` main effects and the
    ``n_interactions`` two-factor interactions of largest absolute size (pp; negative = the
    second reading brings the numbers closer to the paper's)."""
    g = eff[(eff["response"] == "rms") & (eff["kind"] == "main")].dropna(subset=["effect"])
    main = g.loc[g["effect"].abs().sort_values(ascending=False, kind="stable").index].head(n_main)
    top = largest_interactions(eff, "rms", n_interactions)
    field = {f.letter: f.field for f in FACTORS}
    value = {f.letter: _fmt(f.values[1]) for f in FACTORS}
    mains = "; ".join(f"{t} (`{field[t]} = {value[t]}`) {e:+.1f}" for t, e in zip(
        main["term"], main["effect"], strict=True))
    pairs = "; ".join(f"{t[0]} x {t[1]} {e:+.1f}" for t, e in zip(top["term"], top["effect"], strict=True))
    return (f"**Effects on rms** (points; negative: the second reading brings the six numbers "
            f"closer to the paper's). Largest main effects: {mains}. Largest two-factor "
            f"interactions: {pairs} (an interaction is half the difference between a choice's "
            f"effect with the other choice at its second reading and at its first).")


# ---- confirmation ------------------------------------------------------------------------
def pick_confirmed(table: pd.DataFrame, variants: Sequence[Variant], base: FQLConfig,
                   best: int = 4, preset: str = "R000") -> list[Variant]:
    """The ``best`` readings of the sorted screening ``table`` with distinct configurations,
    then today's preset (``preset``) if it is not among them."""
    by = {v.name: v for v in variants}
    out: list[Variant] = []
    seen: set[FQLConfig] = set()
    for name in table["reading"]:
        cfg = by[name].apply(base)
        if cfg in seen:
            continue
        seen.add(cfg)
        out.append(by[name])
        if len(out) == best:
            break
    if preset not in [v.name for v in out]:
        out.append(by[preset])
    return out


def has_paper_shape(steps: Sequence[float], success: bool, long_step: float = 0.45) -> bool:
    """Tables 2 and 3's shape: a successful episode whose last step is the longest action
    (>= ``long_step`` m) and is preceded by a step shorter than the one before it."""
    s = [float(v) for v in steps]
    return bool(success and len(s) >= 3 and s[-1] >= long_step and s[-2] < s[-3])


def shape_shares(agents: TrainedAgents, n_trials: int, trial: int = 0) -> dict[str, float]:
    """Share of seeds (%) whose greedy episode has :func:`has_paper_shape`: at Table 2's
    conditions (0.2 m, 0.1 m/s constant, as notebook 05) and Table 3's (0.1 m, random velocity,
    the draws of trial ``trial``, as notebook 06); NaN where that size was not trained."""
    out = {}
    for key, size in (("table2_shape", pp.TABLE2_SIZE), ("table3_shape", pp.TABLE3_SIZE)):
        if checks.size_position(size, agents.sizes) is None:
            out[key] = math.nan
            continue
        hits = []
        for seed in agents.seeds:
            if key == "table2_shape":
                t = ex.trace_constant(agents, size, int(seed), pp.TABLE2_V)
            else:
                t = ex.trace_random(agents, size, int(seed), trial, n_trials)
            hits.append(has_paper_shape(t["step_length"], str(t["outcome"].iloc[-1]) == "success"))
        out[key] = 100.0 * float(np.mean(hits))
    return out


def threshold_velocity(agents: TrainedAgents, size: float = pp.FIGURE3_SIZE) -> float:
    """Mean over seeds of the highest test velocity (m/s) an agent steps over at ``size`` (seeds
    with no success left out; NaN if none succeeds): Figure 3's threshold."""
    vel = test_velocities(agents.config)
    edges = ex.success_edges(agents, evaluate_agents(agents.q, agents.sizes, agents.config), vel)
    v = edges.loc[np.isclose(edges["size"], size), "v_max_success"].dropna()
    return float(v.mean()) if len(v) else math.nan


def confirm(chosen: Sequence[Variant], base: FQLConfig, paths: Paths, n_trials: int,
            trial: int = 0, progress: bool | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Retrain each chosen reading on ``base`` (its root seed and seeds; the model store keeps
    the agents) and test it: ``(seeds, extra)``, the long per-seed table as :func:`screen`'s and
    per reading the Figure 3 threshold (m/s) and the shape shares (%) of Tables 2 and 3."""
    seeds, extra = [], []
    for v in chosen:
        agents = train_or_load(v.apply(base), paths, snapshots=False, progress=progress)
        nums = per_seed_numbers(agents, n_trials)
        seeds.append(pd.DataFrame({"reading": v.name, "seed": agents.seeds.astype(int), **nums}))
        extra.append({"reading": v.name, "threshold": threshold_velocity(agents),
                      **shape_shares(agents, n_trials, trial)})
    return pd.concat(seeds, ignore_index=True), pd.DataFrame(extra)


def confirmation_table(summary: pd.DataFrame, extra: pd.DataFrame, chosen: Sequence[Variant],
                       screening: pd.DataFrame) -> pd.DataFrame:
    """Per confirmed reading: its screening rank and rms, the confirmation's six means with
    their seed ranges and inside flags, the threshold (m/s), rms, inside count and shape shares."""
    by = {v.name: v for v in chosen}
    rank = dict(zip(screening["reading"], screening["rank"], strict=True))
    srms = dict(zip(screening["reading"], screening["rms"], strict=True))
    out = summary.merge(extra, on="reading")
    out.insert(1, "second readings", [by[r].label for r in out["reading"]])
    out.insert(2, "changes", [by[r].describe() for r in out["reading"]])
    out.insert(3, "screening rank", [int(rank[r]) for r in out["reading"]])
    out.insert(4, "screening rms", [float(srms[r]) for r in out["reading"]])
    return out


def confirmation_shown(table: pd.DataFrame, decimals: int = 1) -> pd.DataFrame:
    """:func:`confirmation_table` for reading, after a row of the paper's values: each number
    as ``mean [5%, 95%]`` with ``*`` when the paper's value is inside the range."""
    rows = [{"reading": "paper", "second readings": "", "seeds": "",
             **{NUMBER_LABELS[n]: f"{t:g}" for n, t in TARGETS.items()},
             "threshold (m/s)": f"{pp.FIGURE3_THRESHOLD:g}", "rms (pp)": "", "inside": "",
             "Table 2 shape (%)": "yes", "Table 3 shape (%)": "yes"}]
    for _, r in table.iterrows():
        row = {"reading": r["reading"], "second readings": r["second readings"], "seeds": str(int(r["n"]))}
        for n in NUMBERS:
            mark = "*" if r[f"{n} inside"] else ""
            row[NUMBER_LABELS[n]] = (f"{r[n]:.{decimals}f} [{r[f'{n} low']:.{decimals}f}, "
                                     f"{r[f'{n} high']:.{decimals}f}]{mark}")
        row["threshold (m/s)"] = "–" if not np.isfinite(r["threshold"]) else f"{r['threshold']:.3f}"
        row["rms (pp)"] = f"{r['rms']:.{decimals}f}"
        row["inside"] = f"{int(r['inside'])} of {len(NUMBERS)}"
        row["Table 2 shape (%)"] = f"{r['table2_shape']:.0f}"
        row["Table 3 shape (%)"] = f"{r['table3_shape']:.0f}"
        rows.append(row)
    return pd.DataFrame(rows)


# ---- verdict and report text --------------------------------------------------------------
def verdict(confirmed: pd.DataFrame, ranges: pd.DataFrame, screening: pd.DataFrame,
            preset: str = "R000", q: tuple[float, float] = RANGE) -> str:
    """The answer, as Markdown, from the tables: :func:`confirmation_table` (``confirmed``),
    :func:`number_ranges` (``ranges``) and :func:`screening_table` (``screening``).

    Either the confirmed readings whose seed ranges contain all six published numbers (the
    closest by rms first), or the closest confirmed reading, the numbers outside its ranges, and
    the published numbers no screened reading's range contains (with the range of the means
    over all screened readings as the evidence)."""
    k = len(NUMBERS)
    span = f"{q[0]:g}-{q[1]:g} %"
    order = confirmed.sort_values(["rms", "reading"], kind="stable")
    full = order[order["inside"] == k]
    n_screen_full = int((screening["inside"] == k).sum())
    best = order.iloc[0]
    seeds = int(best["n"])

    def where(r: pd.Series, n: str) -> str:
        return (f"{NUMBER_LABELS[n]}: {r[n]:.1f} [{r[f'{n} low']:.1f}, {r[f'{n} high']:.1f}] "
                f"against {TARGETS[n]:g}")

    lines = []
    if len(full):
        r = full.iloc[0]
        names = ", ".join(f"{x['reading']} ({x['second readings']})" for _, x in full.iterrows())
        lines.append(f"**A reading reproduces the paper.** Confirmed on {seeds} fresh seeds, "
                     f"{len(full)} reading(s) hold every published number inside the {span} range "
                     f"of their seeds: {names}. Closest of them: **{r['reading']}** "
                     f"({r['changes']}), rms {r['rms']:.1f} points; "
                     + "; ".join(where(r, n) for n in NUMBERS) + ".")
    else:
        out = [n for n in NUMBERS if not best[f"{n} inside"]]
        lines.append(f"**No confirmed reading reproduces the paper.** Closest on {seeds} fresh seeds: "
                     f"**{best['reading']}** ({best['changes']}), rms {best['rms']:.1f} points, "
                     f"{int(best['inside'])} of {k} published numbers inside its {span} seed range; "
                     f"outside: " + "; ".join(where(best, n) for n in out) + ".")
    pre = confirmed[confirmed["reading"] == preset]
    if len(pre):
        p = pre.iloc[0]
        lines.append(f"Today's preset, confirmed the same way: rms {p['rms']:.1f} points, "
                     f"{int(p['inside'])} of {k} inside.")
    unreached = ranges[ranges["readings inside"] == 0]
    reached = ranges[ranges["readings inside"] > 0]
    n_read = int(ranges["readings"].iloc[0])
    if len(unreached):
        lines.append(f"Published numbers that no screened reading reaches (the paper's value lies "
                     f"outside the {span} seed range of all {n_read} readings): " + "; ".join(
                         f"{r['what']} ({r['paper']:g}; screened means from {r['lowest mean']:.1f} "
                         f"to {r['highest mean']:.1f}, per-reading ranges from {r['lowest 5%']:.1f} "
                         f"to {r['highest 95%']:.1f})" for _, r in unreached.iterrows()) + ".")
    else:
        lines.append(f"Every published number lies inside the seed range of at least one of the "
                     f"{n_read} screened readings.")
    if len(reached):
        lines.append(f"Screened readings whose {span} seed range contains the paper's value: "
                     + "; ".join(f"{r['what']}: {int(r['readings inside'])} of {n_read}"
                                 for _, r in reached.iterrows())
                     + f". Screened readings holding all {k} at once: {n_screen_full}.")
    return "\n\n".join(lines)


PLAN_CHANGES: tuple[str, ...] = ()
"""Changes of plan made after the screening was seen, each a paragraph "added after the
screening was seen: what and why" (none so far); see :func:`plan_changes`."""


def plan_changes(base: FQLConfig, factors: Sequence[Factor] = FACTORS,
                 changes: Sequence[str] = PLAN_CHANGES) -> list[str]:
    """The labelled changes of plan: factors planned but not available (held at today's
    reading), then :data:`PLAN_CHANGES`."""
    out = []
    missing = unavailable(base, factors)
    if missing:
        out.append("**Change of plan (made before the screening, not after it): planned factors "
                   "not available.** " + ", ".join(f"{f.letter} `{f.field}`" for f in missing)
                   + " could not be varied (the field does not exist in this version of the "
                   "model); every reading keeps today's reading for them, their design columns "
                   "are idle and their effects are left blank.")
    out.extend(changes)
    return out


def plan_blocks(base: FQLConfig, screen_seeds: int, confirm_seeds: int, confirm_root: int,
                confirm_best: int, n_trials: int, factors: Sequence[Factor] = FACTORS) -> list[str]:
    """The plan, as Markdown blocks, before any result: target, distance, space, design,
    budget (the values are the run's parameters)."""
    runs = 2 ** len(BASE)
    gens = ", ".join(f"{g} = {w}" for g, w in GENERATORS.items())
    n_agents = runs * len(base.obstacle_sizes) * screen_seeds
    return [
        "**Target.** Six published numbers: Table 1's success rates "
        + " / ".join(f"{v:g}" for v in pp.TABLE1_SUCCESS.values())
        + " % at L_obs = " + " / ".join(f"{s:g}" for s in pp.TABLE1_SUCCESS) + " m (the constant-"
        f"velocity sweep); Figure 3's claim that no agent succeeds above "
        f"{pp.FIGURE3_THRESHOLD:g} m/s at {pp.FIGURE3_SIZE:g} m, as a number: the success rate over "
        f"the test velocities above it, 0 % in the paper; the random-velocity rate (0.1 + "
        f"U[-0.1, 0.1] m/s, {pp.TABLE3_SIZE:g} m), about {pp.RANDOM_SUCCESS:g} %. The shapes of "
        "Tables 2 and 3 (long step, short step, long steps, a short step just before the obstacle, "
        "the longest step over it) are reported, not part of the distance: the share of seeds whose "
        "greedy episode at the conditions of notebooks 05 and 06 succeeds with a last step of at "
        "least 0.45 m preceded by a step shorter than the one before it.",
        "**Distance.** `rms`: the root mean square over the six numbers of our mean over seeds "
        "minus the paper's value, in percentage points (the readings are sorted on it). "
        f"`inside`: for each number, whether the paper's value lies inside our "
        f"{RANGE[0]:g}-{RANGE[1]:g} % range over seeds (per-seed rates, ends included), and how "
        "many of the six are inside (0-6).",
        f"**Space.** {len(factors)} open choices, two readings each, the first today's preset; each "
        "is a field of `FQLConfig` (docs/model.md §7). Not factors: the number of training "
        "episodes (the paper states 10,000) and eq. (7)'s literal form (not a learning rule).",
        f"**Design.** A 2^({len(factors)}-{len(GENERATORS)}) fractional factorial: a full factorial "
        f"in {', '.join(BASE)} and the generators {gens} (fixed in code); its shortest defining word "
        f"has {resolution()} letters (resolution {roman(resolution())}), so main effects and two-factor "
        f"interactions are not aliased with each other (checked by a test). Screening: the {runs} "
        f"readings, {screen_seeds} seeds per size (root seed {base.seed}), {base.episodes:,} "
        f"episodes, the Table 1 sweep ({base.n_test_velocities} velocities), Figure 3's number from "
        f"the same sweep and {n_trials} random-velocity trials. Effects: main effects and "
        "two-factor interactions on `rms` and on each number (the mean at the second reading "
        "minus the mean at the first). Confirmation: the best "
        f"{confirm_best} readings by screening `rms` plus today's preset, retrained on "
        f"{confirm_seeds} fresh seeds under root seed {confirm_root}, with Table 1, Figure 3's "
        "number and threshold, the random-velocity rate, `rms`, `inside` and the shapes. Verdict: "
        "a confirmed reading with all six numbers inside its seed range, or the closest reading "
        "and the published numbers no screened reading reaches, with the range of each number "
        "over all screened readings as the evidence.",
        f"**Budget.** {n_agents:,} screening agents x {base.episodes:,} episodes (about half a "
        "microsecond per episode on one core with the compiled trainer) plus their tests, and "
        f"{(confirm_best + 1) * len(base.obstacle_sizes) * confirm_seeds} confirmation agents: "
        "the notebook is planned to run within about 5 minutes on 2 cores; every agent is kept in "
        "the model store, so a rerun loads them.",
    ]


REPORT_TITLE = "Which reading reproduces the paper"
FIGURE_CAPTION = ("Effects of each open choice (second reading minus the preset's), over the screened "
                  "readings: (a) main effects on rms, (b) the largest two-factor interactions on rms, "
                  "(c) the main effects on each of the six numbers.")


def report_blocks(plan: Sequence[str], factors_md: str, changes: Sequence[str], top_md: str,
                  ranges_md: str, confirmation_md: str, verdict_text: str, effects_md: str,
                  figure_md: str, tables: Sequence[str]) -> list[str]:
    """The report section's blocks, in order: the plan and the space (before any result), the
    changes of plan, the screening's best rows, the ranges, the confirmation, the verdict, the
    effects (:func:`effects_text`), the figure and the list of tables."""
    return [
        "The paper leaves choices open that move its numbers (docs/model.md §7). This study "
        "searches the readings of twelve of them together, with a plan fixed before any result "
        "was seen.",
        *plan, factors_md, *changes,
        "**Screening: the ten closest readings** (means over seeds, %; the full table of every "
        "reading is in the tables):", top_md,
        "**Each number over all screened readings** (%):", ranges_md,
        "**Confirmation** (mean [5 %, 95 %] over seeds, `*` where the paper's value is inside; "
        "threshold: mean highest successful velocity at 0.2 m):", confirmation_md,
        verdict_text, effects_md, figure_md,
        "Tables: " + ", ".join(f"`tables/{t}.csv`" for t in tables) + ".",
    ]


__all__ = ["BASE", "FACTORS", "FIGURE_CAPTION", "GENERATORS", "LETTERS", "NUMBERS", "NUMBER_LABELS",
           "PLAN_CHANGES", "RANGE", "REPORT_TITLE", "TARGETS", "Factor", "confirm",
           "confirmation_shown", "confirmation_table", "defining_words", "design", "effects",
           "effects_text",
           "factor_table", "has_paper_shape", "largest_interactions", "number_ranges",
           "per_seed_numbers", "pick_confirmed", "plan_blocks", "plan_changes", "reading_label",
           "reading_name", "reading_variants", "report_blocks", "resolution", "rms_gap", "roman", "screen",
           "screening_table", "seed_range", "shape_shares", "summarize_readings", "term_column",
           "terms", "threshold_velocity", "unavailable", "verdict"]
