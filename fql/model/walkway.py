"""The walkway: the step-over world in the plane (docs/model.md §10; metres, seconds).

``x`` forward as in the sagittal world, ``y`` lateral (to the left). Two point feet with a fixed
heading; a step places the swing foot ``step_length`` ahead of the stance foot and
``STANCE_WIDTH + lateral`` to its own side of it (``lateral`` in ``[LATERAL_MIN, LATERAL_MAX]``,
so the feet never cross). Rectangular flat obstacles ``[x_obs, x_obs + L] x [y_low, y_high]``
move at ``(-v, v_lat)`` during a step (constant within it). The rules, for one step of ``T``
seconds (docs/model.md §10.3), checked in this order:

- stance crash: some obstacle covers the stance foot at some instant of the step (an exact test
  on intervals of time, :func:`covers_during`);
- landing crash: the swing foot lands on an obstacle (its closed rectangle at the end of the step);
- off the walkway: the swing foot lands outside ``|y| <= walkway / 2``;
- success: the swing foot lands beyond the far side of every obstacle;
- otherwise the walk goes on.

With one obstacle covering both feet's lanes (``y_low <= -STANCE_WIDTH / 2``, ``y_high >=
STANCE_WIDTH / 2``), ``v_lat = 0`` and every ``lateral = 0``, every decision is taken by the same
floating-point comparisons as :func:`fql.model.env.step_physics`: the stance test reduces to
``x_obs - v T <= x_rob``, the landing tests to those of the sagittal world.

``plane_physics`` works on numpy arrays of episodes (and obstacles); ``covers_during`` and
``landing_outcome`` are the compiled one-episode forms the planners call.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fql.model.compiled import jit

STANCE_WIDTH = 0.15  # m, lateral distance between the feet when standing (lateral = 0)
LATERAL_MIN, LATERAL_MAX = -0.1, 0.3  # m, the swing foot's lateral placement beyond STANCE_WIDTH
LATERALS = (-0.1, 0.0, 0.1, 0.2, 0.3)  # m, the lattice's lateral placements
WALKWAY_WIDTH = 2.0  # m, the walkway is |y| <= WALKWAY_WIDTH / 2
LEFT, RIGHT = 1.0, -1.0  # the side of a foot: the sign of its lateral placement

# outcome codes of a step in the plane: the sagittal ones, and one more
PLANE_RUNNING, PLANE_SUCCESS, PLANE_CRASH_STANCE, PLANE_CRASH_LANDING, PLANE_OFF_WALKWAY = 0, 1, 2, 3, 4
PLANE_OUTCOMES = ("running", "success", "crash_stance", "crash_landing", "off_walkway")


@jit
def covers_during(px, py, x_near, x_far, size, y_low, y_high, v_near, v_far, v_lat, duration):
    """Whether an obstacle covers the point ``(px, py)`` at some instant of a step (exact).

    At time ``t`` in ``[0, duration]`` the obstacle's ``x`` extent is ``[x_near - v_near t,
    x_far - v_far t + size]`` and its ``y`` extent ``[y_low + v_lat t, y_high + v_lat t]``. The
    world calls it with ``x_near = x_far = x_obs`` and ``v_near = v_far = v``; a planner with
    ``v_near >= v_far`` for the union of the obstacles its velocity uncertainty allows.

    Derivation: both ends of the ``x`` extent only decrease (velocities ``>= 0``) and the near
    one never overtakes the far one, so the times at which ``px`` is inside the extent form one
    closed interval; it meets a part ``[a, b]`` of the step iff the near end has reached ``px``
    by ``b`` and the far end has not passed it at ``a``: ``x_near - v_near b <= px <=
    (x_far - v_far a) + size``. With ``v_lat = 0`` the ``y`` test does not depend on time and
    ``[a, b]`` is the whole step: ``y_low <= py <= y_high`` and ``x_near - v_near T <= px <=
    x_far + size``, for the world the sagittal stance rule ``x_obs' <= x_rob`` computed as
    ``x_obs - v T`` (the far-side test always holds before the obstacle). With ``v_lat != 0``
    the times at which ``py`` is inside the ``y`` extent are the interval between ``(py -
    y_high) / v_lat`` and ``(py - y_low) / v_lat``, cut to the step.
    """
    if v_lat == 0.0:
        if py < y_low or py > y_high:
            return False
        return x_near - v_near * duration <= px and px <= x_far + size
    t0 = (py - y_high) / v_lat
    t1 = (py - y_low) / v_lat
    if t0 > t1:
        t0, t1 = t1, t0
    a = t0 if t0 > 0.0 else 0.0
    b = t1 if t1 < duration else duration
    if a > b:
        return False
    return x_near - v_near * b <= px and px <= (x_far - v_far * a) + size


@jit
def landing_outcome(qx, qy, near_new, far_new, size, y_low_new, y_high_new, half_walkway):
    """The outcome of a landing at ``(qx, qy)`` once the stance foot was safe: landing crash
    (``near_new <= qx <= far_new + size`` and ``y_low_new <= qy <= y_high_new`` for some
    obstacle), off the walkway, success (``qx > far_new + size`` for every obstacle), or
    running; obstacles (arrays) at their end-of-step positions (the world: ``near_new =
    far_new = x_obs'``)."""
    beyond = True
    for i in range(near_new.size):
        far_side = far_new[i] + size[i]
        if not qx > far_side:
            beyond = False
            if qx >= near_new[i] and y_low_new[i] <= qy and qy <= y_high_new[i]:
                return PLANE_CRASH_LANDING
    if qy < -half_walkway or qy > half_walkway:
        return PLANE_OFF_WALKWAY
    return PLANE_SUCCESS if beyond else PLANE_RUNNING


def plane_physics(x_rob: np.ndarray, y_stance: np.ndarray, side: np.ndarray, x_obs: np.ndarray,
                  y_low: np.ndarray, y_high: np.ndarray, step_length: np.ndarray,
                  lateral: np.ndarray, v: np.ndarray, v_lat: np.ndarray, obstacle_size: np.ndarray,
                  duration: Any = 1.0, walkway: float = WALKWAY_WIDTH
                  ) -> tuple[np.ndarray, ...]:
    """One step of ``n`` walks with ``m`` obstacles each, on arrays.

    ``x_rob``, ``y_stance`` (n,): the stance foot; ``side`` (n,): the swing foot's side
    (``LEFT`` +1 or ``RIGHT`` -1); ``x_obs``, ``y_low``, ``y_high``, ``v``, ``v_lat``,
    ``obstacle_size`` (n, m): the obstacles at the start of the step and their velocity
    during it (m/s, ``v >= 0`` towards ``-x``). Returns ``(x_land, y_land, x_obs', y_low',
    y_high', outcome)``: the swing foot's landing point, which is the next stance foot, the
    obstacles at the end of the step, and the outcome code (``PLANE_OUTCOMES``).
    """
    x_land = x_rob + step_length
    y_land = y_stance + side * (STANCE_WIDTH + lateral)
    xr, ys = x_rob[:, None], y_stance[:, None]
    x_new = x_obs - v * duration
    y_low_new, y_high_new = y_low + v_lat * duration, y_high + v_lat * duration
    still = v_lat == 0.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t0 = np.where(still, 0.0, (ys - y_high) / np.where(still, 1.0, v_lat))
        t1 = np.where(still, 0.0, (ys - y_low) / np.where(still, 1.0, v_lat))
    lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
    a = np.where(still, 0.0, np.maximum(lo, 0.0))
    b = np.where(still, duration, np.minimum(hi, duration))
    lateral_in = np.where(still, (y_low <= ys) & (ys <= y_high), a <= b)
    near_end = np.where(still, x_new, x_obs - v * b)
    far_start = np.where(still, x_obs + obstacle_size, (x_obs - v * a) + obstacle_size)
    stance = np.any(lateral_in & (near_end <= xr) & (xr <= far_start), axis=1)
    ql, qy = x_land[:, None], y_land[:, None]
    beyond = ql > x_new + obstacle_size
    landing = np.any(~beyond & (ql >= x_new) & (y_low_new <= qy) & (qy <= y_high_new), axis=1)
    half = walkway / 2.0
    off = (y_land < -half) | (y_land > half)
    success = np.all(beyond, axis=1)
    outcome = np.where(stance, PLANE_CRASH_STANCE, np.where(
        landing, PLANE_CRASH_LANDING, np.where(off, PLANE_OFF_WALKWAY, np.where(
            success, PLANE_SUCCESS, PLANE_RUNNING))))
    return x_land, y_land, x_new, y_low_new, y_high_new, outcome
