"""Notebook 12's figures (docs/model.md §5.6): what choosing the duration buys, step sequences
on a time axis, the learned policy's map ``d_obs -> (s, T)``, and a rerun recording of an
episode on the ``time`` timeline with the real step durations."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from fql.model.config import FQLConfig, check_obstacle_size
from fql.model.env import MAX_OBSTACLE_SIZE, STEP_MAX
from fql.views.recording import APP_EPISODES, COLORS, LEFT, NS, OBSTACLE_HEIGHT, RIGHT, swing_foot, write_rrd

SIZE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")


def _base_and_variant(name: str) -> tuple[str, str]:
    for tail in (", joint, band v T", ", joint", ", independent"):
        if name.endswith(tail):
            return name[: -len(tail)], tail[2:]
    return name, ""


MARKERS = {"": "o", "joint": "o", "independent": "s", "joint, band v T": "^"}


def gains(long: pd.DataFrame, protocols: dict[str, str], fixed: str, chosen: str) -> plt.Figure:
    """One panel per protocol: for every planner and size, the success rate with T = 1 s
    (hollow) and with T chosen (filled; FQL: circle joint, square independent, triangle joint
    with the band in units of v T), joined by a line (the gain)."""
    import textwrap

    fig, axes = plt.subplots(len(protocols), 1, figsize=(12, 4.6 * len(protocols)), squeeze=False)
    for ax, (key, title) in zip(axes[:, 0], protocols.items(), strict=True):
        g = long[long["protocol"] == key].copy()
        parts = [_base_and_variant(n) for n in g["planner"]]
        g["base"], g["variant"] = [p[0] for p in parts], [p[1] for p in parts]
        names = list(dict.fromkeys(g["base"]))
        sizes = sorted(set(g["L_obs (m)"]))
        for j, size in enumerate(sizes):
            c = SIZE_COLOURS[j % len(SIZE_COLOURS)]
            for i, name in enumerate(names):
                x = i + (j - (len(sizes) - 1) / 2) * 0.19
                r = g[(g["base"] == name) & np.isclose(g["L_obs (m)"], size)]
                a = r.loc[r["duration"] == fixed, "mean (%)"]
                for _, b in r[r["duration"] == chosen].iterrows():
                    if len(a):
                        ax.plot([x, x], [a.iloc[0], b["mean (%)"]], color=c, lw=1.0)
                    ax.plot(x, b["mean (%)"], MARKERS.get(b["variant"], "o"), color=c, ms=5.5,
                            label=f"$L_{{obs}}$ = {size:g} m" if i == 0 else None)
                if len(a):
                    ax.plot(x, a.iloc[0], "o", mfc="white", mec=c, ms=6.5, zorder=5)
        ax.set_xticks(range(len(names)), [textwrap.fill(n, 16) for n in names], fontsize=7)
        ax.set_ylabel("success rate (%)")
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3, axis="y")
        ax.set_title(f"{title}: hollow T = 1 s, filled T chosen (FQL: o joint, s independent, "
                     "^ joint with band v T)", fontsize=9)
        ax.legend(fontsize=8, ncol=4, loc="lower left")
    fig.tight_layout()
    return fig


def step_sequences(panels: list[tuple[pd.DataFrame, str]], size: float, initial_distance: float
                   ) -> plt.Figure:
    """Position (m) against time (s) for traced episodes (one panel each): the two feet (step
    lines, a dot where each lands, labelled with the step's length and duration) and the
    obstacle (shaded between its near and far sides)."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 3.6 * len(panels)), squeeze=False)
    for ax, (trace, title) in zip(axes[:, 0], panels, strict=True):
        t = np.concatenate([[0.0], trace["t_end"].to_numpy()])
        near = np.concatenate([[initial_distance], trace["x_obs"].to_numpy()])
        ax.fill_between(t, near, near + size, color=np.array(COLORS["obstacle"]) / 255, alpha=0.3,
                        lw=0, label=f"obstacle ({size:g} m)")
        ax.plot(t, near, color=np.array(COLORS["obstacle"]) / 255, lw=1)
        feet = {LEFT: [(0.0, 0.0)], RIGHT: [(0.0, 0.0)]}
        for r in trace.itertuples(index=False):
            foot = swing_foot(int(r.step))
            feet[foot].append((r.t_end, r.x_rob))
            ax.annotate(f"{r.step_length:.2f} m\n{r.duration:.2f} s", (r.t_end, r.x_rob),
                        textcoords="offset points", xytext=(-4, 8), fontsize=6.5, ha="right")
        for foot, pts in feet.items():
            tt = [p[0] for p in pts] + [t[-1]]
            xx = [p[1] for p in pts] + [pts[-1][1]]
            ax.step(tt, xx, where="post", color=np.array(COLORS[foot]) / 255, lw=1.5,
                    label=f"{foot} foot")
            ax.plot([p[0] for p in pts[1:]], [p[1] for p in pts[1:]], "o",
                    color=np.array(COLORS[foot]) / 255, ms=4)
        for x in t[1:]:
            ax.axvline(x, color="0.85", lw=0.6, zorder=0)
        last = trace.iloc[-1]
        ax.set_title(f"{title}: {last['outcome']} after {len(trace)} steps, {t[-1]:.2f} s", fontsize=10)
        ax.set_xlabel("time (s); grey lines: double supports (a foot lands)")
        ax.set_ylabel("position x (m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def policy_map(curves: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]], title: str) -> plt.Figure:
    """``d_obs -> s`` (top) and ``d_obs -> T`` (bottom), one line per ``(label, d, s, T)``."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (label, d, s, t) in enumerate(curves):
        style = "-" if i % 2 == 0 else "--"
        c = SIZE_COLOURS[(i // 2) % len(SIZE_COLOURS)]
        a1.plot(d, s, style, color=c, lw=1.3, label=label)
        a2.plot(d, t, style, color=c, lw=1.3)
    a1.set_ylabel("step length s (m)")
    a2.set_ylabel("step duration T (s)")
    a2.set_xlabel("gap to the obstacle $d_{obs}$ (m)")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    a1.legend(fontsize=7, ncol=2)
    a1.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def learning_curve(curve: pd.DataFrame, targets: dict[float, float]) -> plt.Figure:
    """Random-velocity success (%) of snapshots against training episodes, per size, with the
    DP policy's rate (dotted) as target."""
    fig, ax = plt.subplots(figsize=(7.5, 4))
    for j, (size, g) in enumerate(curve.groupby("L_obs (m)", sort=True)):
        c = SIZE_COLOURS[j % len(SIZE_COLOURS)]
        ax.plot(g["episode"], g["mean (%)"], "o-", color=c, ms=3, label=f"$L_{{obs}}$ = {size:g} m")
        ax.fill_between(g["episode"], g["ci_low (%)"], g["ci_high (%)"], color=c, alpha=0.2, lw=0)
        if size in targets:
            ax.axhline(targets[size], color=c, ls=":", lw=1)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("success on the random-velocity trials (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


# ---- rerun --------------------------------------------------------------------------------------
SAMPLES_PER_STEP = 20  # samples of the motion within one step, whatever its duration


def timed_blueprint(config: FQLConfig) -> rrb.Blueprint:
    """The side view framed on the walk (m; heights drawn downwards, flipped as in
    :func:`fql.views.recording.episode_blueprint`), the events and description, and the
    planner's series (length and gap, duration, v_obs, reward); time panel on ``time``."""
    x_max = float(config.initial_distance) + MAX_OBSTACLE_SIZE + STEP_MAX + 0.1
    world = rrb.Spatial2DView(origin="/", contents=["/world/**"],
                              name="world, side view (m; blue: left foot, orange: right foot)",
                              visual_bounds=rrb.VisualBounds2D(x_range=(-0.25, x_max),
                                                               y_range=(-0.5, 0.1)))
    series = rrb.Vertical(
        rrb.TimeSeriesView(name="step length, d_obs (m)",
                           contents=["/planner/step_length", "/planner/d_obs"]),
        rrb.TimeSeriesView(name="step duration (s)", contents=["/planner/duration"]),
        rrb.TimeSeriesView(name="v_obs (m/s)", contents=["/planner/v_obs"]),
        rrb.TimeSeriesView(name="reward", contents=["/planner/reward"]))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(world, rrb.Tabs(rrb.TextLogView(origin="events", name="events"),
                                         rrb.TextDocumentView(origin="description",
                                                              name="description")),
                         row_shares=[3, 2]),
            series, column_shares=[3, 2]),
        rrb.TimePanel(timeline="time", expanded=True),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False)


def record_timed_episode(path: Path, trace: pd.DataFrame, config: FQLConfig, size: float,
                         name: str, notes: str = "") -> Path:
    """Write one traced episode with durations (:func:`fql.studies.durations.example_trace`)
    to ``path`` (``.rrd``): timelines ``step`` and ``time`` (the real time, s: step ``k`` runs
    from ``t_start`` to ``t_end``); entities ``world/obstacle``, ``world/feet/left|right``,
    ``world/footprints``, scalars ``planner/step_length`` (m), ``planner/duration`` (s),
    ``planner/d_obs`` (m), ``planner/v_obs`` (m/s), ``planner/reward``, and ``events/steps``."""
    size = check_obstacle_size(size, "size")

    def fill(rec: rr.RecordingStream) -> None:
        def at(step: int, seconds: float) -> None:
            rec.set_time("step", sequence=step)
            rec.set_time("time", duration=np.timedelta64(int(round(seconds * NS)), "ns"))

        rec.log("description", rr.TextDocument(
            f"# {name}\n\nObstacle {size:.2f} m; outcome **{trace['outcome'].iloc[-1]}** after "
            f"{len(trace)} steps and {trace['t_end'].iloc[-1]:.2f} s. {notes}\n",
            media_type=rr.MediaType.MARKDOWN), static=True)
        rec.log("world/ground", rr.LineStrips2D([[[-0.5, 0.0], [config.initial_distance + 1.0, 0.0]]],
                                                colors=COLORS["ground"]), static=True)
        feet = {LEFT: 0.0, RIGHT: 0.0}
        landed = [[0.0, 0.0]]
        x_obs = float(config.initial_distance)
        at(0, 0.0)
        rec.log("world/footprints", rr.Points2D(landed, colors=COLORS["footprint"], radii=0.012))
        for r in trace.itertuples(index=False):
            k, foot = int(r.step), swing_foot(int(r.step))
            at(k, float(r.t_start))
            for ent, val in (("planner/step_length", r.step_length), ("planner/duration", r.duration),
                             ("planner/d_obs", r.d_obs), ("planner/v_obs", r.v_obs)):
                rec.log(ent, rr.Scalars(float(val)))
            rec.log("events/steps", rr.TextLog(
                f"step {k}: d_obs {r.d_obs:.3f} m, v_obs {r.v_obs:.3f} m/s -> {r.step_length:.3f} m "
                f"in {r.duration:.2f} s with the {foot} foot"))
            start, end = feet[foot], float(r.x_rob)
            for j in range(SAMPLES_PER_STEP + 1):
                phase = j / SAMPLES_PER_STEP
                at(k, float(r.t_start) + phase * float(r.duration))
                xo = float(r.x_obs) if j == SAMPLES_PER_STEP else x_obs - r.v * r.duration * phase
                rec.log("world/obstacle", rr.Boxes2D(mins=[[xo, -OBSTACLE_HEIGHT]],
                                                     sizes=[[size, OBSTACLE_HEIGHT]],
                                                     colors=COLORS["obstacle"]))
                pos = dict(feet)
                pos[foot] = start + (end - start) * phase
                for f in (LEFT, RIGHT):
                    y = 0.1 * np.sin(np.pi * phase) if f == foot and j < SAMPLES_PER_STEP else 0.0
                    rec.log(f"world/feet/{f}", rr.Points2D([[pos[f], -y]], colors=COLORS[f], radii=0.03))
            feet[foot], x_obs = end, float(r.x_obs)
            landed.append([end, 0.0])
            rec.log("world/footprints", rr.Points2D(landed, colors=COLORS["footprint"], radii=0.012))
            rec.log("planner/reward", rr.Scalars(float(r.reward)))
            if r.outcome != "running":
                rec.log("events/outcome", rr.TextLog(f"{r.outcome} at {r.t_end:.2f} s (step {k})"))

    return write_rrd(path, name, APP_EPISODES + "-timed", timed_blueprint(config), fill)


__all__ = ["gains", "learning_curve", "policy_map", "record_timed_episode", "step_sequences"]
