"""A planar biped for drawing: joint trajectories designed from the positions of the feet.

The model moves feet only (a step is a new front-foot position, :mod:`fql.model.env`). Here a
hip and two legs of two links each (thigh :data:`THIGH`, shank :data:`SHANK`, m) walk those
footsteps, for the viewer and the figures; the model's rules do not change.

- The hip stays at :data:`HIP_HEIGHT` m and moves at constant speed during each step, from
  midway between the feet before the step to midway between them after it.
- The swing foot moves forward with a cycloid (zero speed at lift-off and at touch-down) on an
  arc ``SWING_HEIGHT sin(pi s)`` m high (``s`` the phase of the step, 0..1); wherever it is
  above the obstacle (drawn :data:`OBSTACLE_HEIGHT` m high, moving with the model's velocity)
  it is lifted to at least :data:`OBSTACLE_HEIGHT` + :data:`CLEARANCE` m. A foot that lands
  on the obstacle (``crash_landing``) ends on its top.
- A walk on the walkway (docs/model.md §9) is drawn by the same biped seen along ``y``: the
  feet step with their ``x``, several obstacles move at their own velocities, and the swing
  foot is lifted over an obstacle only where it passes over it in the plane (with the walk's
  lateral columns, :data:`LATERAL`), not where it walks beside it.
- Both legs by inverse kinematics at every sample (:func:`inverse_kinematics`): the hip angle
  is the thigh's angle from the downward vertical (rad, positive forward), the knee angle
  the flexion between thigh and shank (rad, >= 0, the knee in front of the hip-foot line).
  A foot farther from the hip than the leg's length raises :class:`UnreachableStep`: a leg is
  never drawn broken.

Units: metres, seconds, radians. Pure numpy; nothing here draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

THIGH = 0.4  # m, hip to knee
SHANK = 0.4  # m, knee to foot
HIP_HEIGHT = 0.72  # m, height of the hip above the ground (fixed)
SWING_HEIGHT = 0.10  # m, apex of the swing foot's arc
OBSTACLE_HEIGHT = 0.05  # m, drawn height of the (flat) obstacle: drawing and clearance only
CLEARANCE = 0.02  # m, the swing foot passes at least this much above the obstacle's top
FOOT_MARGIN = 0.02  # m, half-length of a foot: "above the obstacle" includes this margin
SAMPLE_DT = 0.05  # s, sampling of the motion within one step
SUBSTEPS = 20  # samples per step of 1 s
NS = 1_000_000_000  # nanoseconds per second
HIP_LIMITS = (np.deg2rad(-45.0), np.deg2rad(60.0))  # rad, hip angle range of every drawn episode
KNEE_LIMITS = (0.0, np.deg2rad(120.0))  # rad, knee flexion range
LEFT, RIGHT = "left", "right"


class UnreachableStep(ValueError):
    """A foot position the leg cannot reach from the hip (the step is not drawn)."""


@dataclass(frozen=True)
class Legs:
    """The biped's geometry (m): ``thigh``, ``shank`` (> 0) and ``hip_height`` (> 0)."""

    thigh: float = THIGH
    shank: float = SHANK
    hip_height: float = HIP_HEIGHT

    def __post_init__(self) -> None:
        for name in ("thigh", "shank", "hip_height"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v!r} is invalid: allowed a length > 0 m")


def swing_foot(k: int) -> str:
    """The foot that swings during step ``k`` (1-based): right on odd steps, left on even."""
    return RIGHT if k % 2 == 1 else LEFT


def inverse_kinematics(hip: np.ndarray, foot: np.ndarray, legs: Legs = Legs()
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Hip and knee angles (rad) that put the foot at ``foot (n, 2)`` from the hip at
    ``hip (n, 2)`` (x forward, y up, m). Raises :class:`UnreachableStep` if a foot is out of
    the leg's reach (farther than ``thigh + shank`` or nearer than ``|thigh - shank|``)."""
    hip, foot = np.atleast_2d(hip).astype(float), np.atleast_2d(foot).astype(float)
    dx, dy = foot[:, 0] - hip[:, 0], foot[:, 1] - hip[:, 1]
    dist = np.hypot(dx, dy)
    a, b = legs.thigh, legs.shank
    bad = (dist > a + b) | (dist < abs(a - b))
    if bad.any():
        i = int(np.argmax(bad))
        raise UnreachableStep(f"foot at ({foot[i, 0]:.3f}, {foot[i, 1]:.3f}) m is {dist[i]:.3f} m "
                              f"from the hip at ({hip[i, 0]:.3f}, {hip[i, 1]:.3f}) m: allowed "
                              f"[{abs(a - b):.3f}, {a + b:.3f}] m (thigh + shank)")
    knee = np.pi - np.arccos(np.clip((a * a + b * b - dist * dist) / (2 * a * b), -1.0, 1.0))
    line = np.arctan2(dx, -dy)  # hip-to-foot line from the downward vertical, forward positive
    hip_angle = line + np.arccos(np.clip((a * a + dist * dist - b * b) / (2 * a * dist), -1.0, 1.0))
    return hip_angle, knee


def forward_kinematics(hip: np.ndarray, hip_angle: np.ndarray, knee_angle: np.ndarray,
                       legs: Legs = Legs()) -> tuple[np.ndarray, np.ndarray]:
    """Knee and foot positions ``(n, 2)`` (m) of a leg with these angles (rad)."""
    hip = np.atleast_2d(hip).astype(float)
    knee = hip + legs.thigh * np.stack([np.sin(hip_angle), -np.cos(hip_angle)], axis=1)
    shank = hip_angle - knee_angle  # the shank's angle from the downward vertical
    foot = knee + legs.shank * np.stack([np.sin(shank), -np.cos(shank)], axis=1)
    return knee, foot


def _check_trace(trace: pd.DataFrame) -> None:
    need = {"step", "v", "x_rob", "x_obs", "outcome"}
    missing = sorted(need - set(trace.columns))
    if missing or len(trace) == 0:
        raise ValueError(f"trace is invalid (missing columns {missing}, {len(trace)} rows): "
                         "allowed a non-empty DataFrame from trace_episode or simulate_sequence")


def step_times(trace: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """When each step of ``trace`` starts (s, lift-off of the swing foot) and how long it lasts
    (s): from its ``duration`` column (docs/model.md §1.2; each step starts where the ones
    before it end), else ``k - 1`` and 1 s (the paper's steps)."""
    if "duration" not in trace.columns:
        return np.arange(len(trace), dtype=float), np.ones(len(trace))
    durations = trace["duration"].to_numpy(dtype=float)
    return np.concatenate([[0.0], np.cumsum(durations)[:-1]]), durations


def swing_phase(s: float) -> float:
    """How far the swing foot has gone at phase ``s`` (0..1) of its step, 0..1: a cycloid, zero
    speed at lift-off and at touch-down."""
    return s - np.sin(2 * np.pi * s) / (2 * np.pi)


# a walk's lateral columns (docs/model.md §9): the stance foot's, the swing foot's (at lift-off)
# and the landing's y (m), the obstacles' y_low, y_high at the step's start (m) and v_lat (m/s)
LATERAL = ("y_stance", "y_swing", "y_land", "y_low", "y_high", "v_lat")


def walk(trace: pd.DataFrame, initial_distance, size, legs: Legs | None = Legs()) -> pd.DataFrame:
    """The biped walking the footsteps of ``trace`` (one row per step: ``step``, ``v`` (m/s),
    ``x_rob``, ``x_obs`` (m, after the step), ``outcome``, and optionally ``duration`` (s,
    docs/model.md §1.2)), obstacle ``size`` m (None: no obstacle to clear), one row per sample:
    step 0 at ``t = 0``, then :data:`SUBSTEPS` samples per step ``k`` at ``t = k - 1 + j *
    SAMPLE_DT`` (``j = 1..``), or with durations at ``t = t_k + j * T_k / SUBSTEPS``
    (:func:`step_times`; the obstacle moves ``v T_k`` over the step).

    Several obstacles (a walk on the walkway, docs/model.md §9): ``initial_distance`` and
    ``size`` one entry per obstacle, and per row ``v`` and ``x_obs`` lists; the side view is then
    the walk seen along ``y``. With the lateral columns :data:`LATERAL` (the stance foot's,
    the swing foot's and the landing's ``y``, m; the obstacles' ``y_low``, ``y_high`` at the
    step's start, m, and their ``v_lat``, m/s, lists), the swing foot clears only an obstacle it
    passes over in the plane (one it walks beside is not stepped over), and the output has
    ``lateral_left``, ``lateral_right`` (the feet's ``y``, m: the swing foot moves with the same
    phase as along ``x``) and ``lateral_low``, ``lateral_high`` (lists, m).

    Columns: ``step``, ``j``, ``t`` (s), ``t_ns``, ``x_obs`` (near side, m; a list with several
    obstacles), ``swing`` (the foot in the air, or ``""``), ``swing_from``, ``swing_to`` (m),
    ``over_obstacle`` (the swing foot is above an obstacle), ``x_left``, ``y_left``,
    ``x_right``, ``y_right`` (feet, m, y up), and with ``legs``: ``hip_x``, ``hip_y``,
    ``knee_x_<foot>``, ``knee_y_<foot>`` (m), ``hip_<foot>``, ``knee_<foot>`` (rad). At ``j =
    SUBSTEPS`` the feet are where the trace puts them. Raises :class:`UnreachableStep` naming
    the step a leg cannot reach.
    """
    _check_trace(trace)
    several = np.ndim(initial_distance) > 0
    sizes = None if size is None else np.atleast_1d(np.asarray(size, dtype=float))
    lateral = set(LATERAL) <= set(trace.columns)
    feet = {LEFT: 0.0, RIGHT: 0.0}
    x_obs = np.atleast_1d(np.asarray(initial_distance, dtype=float))

    def near(xo: np.ndarray):
        return xo.tolist() if several else float(xo[0])

    rows = [{"step": 0, "j": 0, "t_ns": 0, "x_obs": near(x_obs), "swing": "", "swing_from": 0.0,
             "swing_to": 0.0, "over_obstacle": False, "x_left": 0.0, "y_left": 0.0,
             "x_right": 0.0, "y_right": 0.0}]
    if lateral:
        first = trace.iloc[0]
        swing = swing_foot(int(first["step"]))
        rows[0] |= {f"lateral_{swing}": float(first["y_swing"]),
                    f"lateral_{LEFT if swing == RIGHT else RIGHT}": float(first["y_stance"]),
                    "lateral_low": list(first["y_low"]), "lateral_high": list(first["y_high"])}
    starts, durations = step_times(trace)
    with_durations = "duration" in trace.columns
    for r, t0, dur in zip(trace.itertuples(index=False), starts, durations, strict=True):
        k, foot = int(r.step), swing_foot(int(r.step))
        start, end = feet[foot], float(r.x_rob)
        v = np.atleast_1d(np.asarray(r.v, dtype=float)) * dur  # m per step
        after = np.atleast_1d(np.asarray(r.x_obs, dtype=float))
        landed_on = size is not None and str(r.outcome) == "crash_landing"  # on its top
        if lateral:
            y_low, y_high = np.asarray(r.y_low, dtype=float), np.asarray(r.y_high, dtype=float)
            v_lat = np.asarray(r.v_lat, dtype=float) * dur
        for j in range(1, SUBSTEPS + 1):
            s = j / SUBSTEPS  # phase of the step, 0..1
            last = j == SUBSTEPS
            x = end if last else start + (end - start) * swing_phase(s)
            xo = after if last else x_obs - v * s
            y = 0.0 if last else SWING_HEIGHT * float(np.sin(np.pi * s))
            above = np.zeros(xo.size, bool) if sizes is None \
                else (xo - FOOT_MARGIN <= x) & (x <= xo + sizes + FOOT_MARGIN)
            row = {}
            if lateral:
                lat = float(r.y_land) if last \
                    else r.y_swing + (r.y_land - r.y_swing) * swing_phase(s)
                lo, hi = y_low + v_lat * s, y_high + v_lat * s
                above &= (lo - FOOT_MARGIN <= lat) & (lat <= hi + FOOT_MARGIN)
                row = {f"lateral_{foot}": lat,
                       f"lateral_{LEFT if foot == RIGHT else RIGHT}": float(r.y_stance),
                       "lateral_low": lo.tolist(), "lateral_high": hi.tolist()}
            over = bool(above.any())
            if last and landed_on:
                y = OBSTACLE_HEIGHT
            elif over and not last:
                y = max(y, OBSTACLE_HEIGHT + CLEARANCE)
            pos, height = dict(feet), {LEFT: 0.0, RIGHT: 0.0}
            pos[foot], height[foot] = x, y
            t_ns = int(round((t0 + s * dur) * NS)) if with_durations \
                else (k - 1) * NS + j * (NS // SUBSTEPS)
            rows.append({"step": k, "j": j, "t_ns": t_ns,
                         "x_obs": near(xo), "swing": foot, "swing_from": start, "swing_to": end,
                         "over_obstacle": over, "x_left": pos[LEFT], "y_left": height[LEFT],
                         "x_right": pos[RIGHT], "y_right": height[RIGHT]} | row)
        feet[foot] = end
        x_obs = after
    out = pd.DataFrame(rows)
    out.insert(2, "t", out["t_ns"] / NS)
    if legs is None:
        return out
    # the hip: midway between the feet at every double support, constant speed in between
    ends = out["j"].isin([0, SUBSTEPS]).to_numpy()  # start, then the end of every step
    mid = ((out["x_left"] + out["x_right"]) / 2).to_numpy()[ends]  # mid[k]: after step k
    steps = out["step"].to_numpy()
    hip_start, hip_end = mid[np.maximum(steps - 1, 0)], mid[steps]
    phase = out["j"].to_numpy() / SUBSTEPS
    out["hip_x"] = hip_start + (hip_end - hip_start) * phase
    out["hip_y"] = legs.hip_height
    hip = out[["hip_x", "hip_y"]].to_numpy()
    for f in (LEFT, RIGHT):
        try:
            ha, ka = inverse_kinematics(hip, out[[f"x_{f}", f"y_{f}"]].to_numpy(), legs)
        except UnreachableStep as e:
            dist = np.hypot(out[f"x_{f}"] - out["hip_x"], out[f"y_{f}"] - out["hip_y"])
            k = int(out["step"].iloc[int(np.argmax(dist.to_numpy() > legs.thigh + legs.shank))])
            raise UnreachableStep(f"step {k}, {f} leg: {e}") from None
        knee, _ = forward_kinematics(hip, ha, ka, legs)
        out[f"knee_x_{f}"], out[f"knee_y_{f}"] = knee[:, 0], knee[:, 1]
        out[f"hip_{f}"], out[f"knee_{f}"] = ha, ka
    return out


def within_limits(motion: pd.DataFrame) -> bool:
    """Every hip and knee angle of ``motion`` (:func:`walk`) within :data:`HIP_LIMITS` and
    :data:`KNEE_LIMITS`."""
    ok = True
    for f in (LEFT, RIGHT):
        ok &= bool(np.all((motion[f"hip_{f}"] >= HIP_LIMITS[0]) & (motion[f"hip_{f}"] <= HIP_LIMITS[1])))
        ok &= bool(np.all((motion[f"knee_{f}"] >= KNEE_LIMITS[0])
                          & (motion[f"knee_{f}"] <= KNEE_LIMITS[1])))
    return ok


def joint_ranges(motion: pd.DataFrame, name: str) -> pd.DataFrame:
    """The range (degrees) of every joint of ``motion`` (:func:`walk`): one row per leg and
    joint, columns ``walk`` (``name``), ``leg``, ``joint``, ``min_deg``, ``max_deg``,
    ``limit_low_deg``, ``limit_high_deg``."""
    rows = []
    for f in (LEFT, RIGHT):
        for joint, lim in (("hip", HIP_LIMITS), ("knee", KNEE_LIMITS)):
            a = np.rad2deg(motion[f"{joint}_{f}"].to_numpy())
            rows.append({"walk": name, "leg": f, "joint": joint, "min_deg": float(a.min()),
                         "max_deg": float(a.max()), "limit_low_deg": float(np.rad2deg(lim[0])),
                         "limit_high_deg": float(np.rad2deg(lim[1]))})
    return pd.DataFrame(rows)
