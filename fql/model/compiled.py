"""Compiled (numba) FQL training and greedy evaluation, one agent or one episode at a time.

The same equations as :mod:`fql.model.agent` and :mod:`fql.model.train`, with one output or
two (the step's duration, docs/model.md §4.2), written as scalar loops over one agent's steps,
so that a core runs them at its own speed. Each agent still draws from its own numpy stream in
the trainer's order (two uniforms for the first episode, then ``3 R + 3`` per step, ``6 R + 3``
with two tables): the stream is drawn in blocks here and handed to the loop, and since a
generator's stream does not depend on how it is chunked, every q-table, snapshot and mean
|TD error| is bit-identical to :func:`fql.model.train.train_batch_numpy`. The 1-s world (no
duration output) and the default world (no rule switch of docs/model.md §7) are compiled as
specialisations of their own (``None`` arguments), as fast as loops written without them.

Bit-identity rests on doing every floating-point operation as numpy does it: sums over the
firing rules are taken in rule order starting from the first term (numpy reduces an ``(R, n)``
array along axis 0 row by row, ``((a0 + a1) + a2) + a3``), ``maximum``/``minimum`` keep numpy's
choice between equal values, and no fast-math flag is set (numba then leaves every multiply
and add separate: no fused multiply-add).

Compiled code is cached on disk (:mod:`fql.model.compile_cache`: ``NUMBA_CACHE_DIR``, by default
``.cache/numba`` at the top of the repository), so that only the first run pays the compilation;
a damaged cache entry is dropped and compiled anew.
"""

from __future__ import annotations

import math

from fql.model import compile_cache  # noqa: F401  (first: sets NUMBA_CACHE_DIR, guards the cache)

# isort: split
import numba  # (after NUMBA_CACHE_DIR is set)
import numpy as np  # noqa: E402

from fql.model.config import FQLConfig  # noqa: E402
from fql.model.env import (  # noqa: E402
    CRASH_LANDING,
    CRASH_STANCE,
    DT,
    FIRST_SIDE,
    MAX_OBSTACLE_SIZE,
    NO_OBSTACLE_GAP,
    OFF_WALKWAY,
    R_CLOSE,
    R_CRASH,
    R_FAR,
    R_READY,
    R_SUCCESS,
    READY_HIGH,
    READY_LOW,
    RUNNING,
    STANCE_WIDTH,
    START_Y,
    STEP_MAX,
    STEP_MIN,
    SUCCESS,
    T_MAX,
    T_MIN,
)
from fql.model.fis import RuleBase  # noqa: E402
from fql.model.velocity import training_velocity  # noqa: E402
from fql.runtime.seeding import agent_generator, episode_sizes  # noqa: E402

N_FIRE = 4  # firing rules of the two-input rule base (v_obs, d_obs)
BLOCK_STEPS = 4096  # steps of uniforms drawn per block and agent (does not change any result)

jit = numba.njit(cache=True, nogil=True, error_model="numpy")
jit_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")


# -- helpers with numpy's exact semantics ------------------------------------------------------
# np.maximum(a, b) is ``a if (a >= b or isnan(a)) else b``: the same as below for every value
# met here (all finite: the configuration is validated finite and every update is bounded);
# the NaN test left out makes the loop about a third faster.
@jit
def _maximum(a, b):
    return a if a >= b else b  # np.maximum (keeps a on a tie: max(-0.0, 0.0) is -0.0)


@jit
def _minimum(a, b):
    return a if a <= b else b  # np.minimum


@jit
def _bracket(x, low, inv_width, centres, uniform):
    """:meth:`fql.model.fis.StrongPartition.bracket` of one value: ``(i, w)``."""
    n = centres.size
    if uniform:
        p = _minimum(_maximum((x - low) * inv_width, 0.0), n - 1.0)
        i = min(np.int64(p), n - 2)
        return i, p - i
    xc = _minimum(_maximum(x, centres[0]), centres[n - 1])
    i = np.searchsorted(centres, xc, side="right") - 1
    i = min(max(i, 0), n - 2)
    return i, (xc - centres[i]) / (centres[i + 1] - centres[i])


@jit
def _fire(d_obs, v_obs, fis, cv, cd, rules, alpha):
    """Eq. (2): the four firing rules (ascending) and strengths, into ``rules`` and ``alpha``."""
    iv, wv = _bracket(v_obs, fis[0], fis[1], cv, fis[2] != 0.0)
    jd, wd = _bracket(d_obs, fis[3], fis[4], cd, fis[5] != 0.0)
    n_d = cd.size
    base = iv * n_d + jd
    mv0, md0 = 1.0 - wv, 1.0 - wd
    rules[0], rules[1], rules[2], rules[3] = base, base + 1, base + n_d, base + n_d + 1
    alpha[0], alpha[1], alpha[2], alpha[3] = mv0 * md0, mv0 * wd, wv * md0, wv * wd


@jit
def _end_scale(x, centres):
    """:meth:`fql.model.fis.StrongPartition.end_scale` of one value (triangular end sets)."""
    n = centres.size
    if x < centres[0]:
        return _maximum(1.0 - (centres[0] - x) / (centres[1] - centres[0]), 0.0)
    if x > centres[n - 1]:
        return _maximum(1.0 - (x - centres[n - 1]) / (centres[n - 1] - centres[n - 2]), 0.0)
    return 1.0


@jit_inline
def _fire_ends(d_obs, v_obs, fis, cv, cd, rules, alpha):
    """:func:`_fire` with triangular end sets: each input's two memberships times its
    :func:`_end_scale` (eq. 2 unnormalised). Called apart from :func:`_fire` (``if triangles:
    _fire_ends(...) else: _fire(...)``): folding the two into one function with the flag as an
    argument makes the default loops about four times slower, even with the flag constant."""
    iv, wv = _bracket(v_obs, fis[0], fis[1], cv, fis[2] != 0.0)
    jd, wd = _bracket(d_obs, fis[3], fis[4], cd, fis[5] != 0.0)
    sv, sd = _end_scale(v_obs, cv), _end_scale(d_obs, cd)
    n_d = cd.size
    base = iv * n_d + jd
    mv0, mv1 = (1.0 - wv) * sv, wv * sv
    md0, md1 = (1.0 - wd) * sd, wd * sd
    rules[0], rules[1], rules[2], rules[3] = base, base + 1, base + n_d, base + n_d + 1
    alpha[0], alpha[1], alpha[2], alpha[3] = mv0 * md0, mv0 * md1, mv1 * md0, mv1 * md1


@jit
def _row_max(q, k, lo=0, n=-1):
    """The largest of ``q[k, lo:lo + n]`` (every column for ``n = -1``), a running maximum that
    keeps the first of equal values (as numpy's ``max``)."""
    n = q.shape[1] - lo if n < 0 else n
    m = q[k, lo]
    for a in range(lo + 1, lo + n):
        m = _maximum(m, q[k, a])
    return m


@jit
def _value(q, rules, alpha, lo=0, n=-1):
    """Eq. (6): ``sum_k alpha_k max_l q_k^l`` over the columns ``lo:lo + n``, summed in rule
    order."""
    v = alpha[0] * _row_max(q, rules[0], lo, n)
    for c in range(1, N_FIRE):
        v += alpha[c] * _row_max(q, rules[c], lo, n)
    return v


@jit
def _pick(q, k, u_tie, lo=0, n=-1):
    """Best column of row ``k`` among ``lo:lo + n`` (every column for ``n = -1``): the
    ``floor(u count)``-th of the tied best (as ``pick_tied``), in one pass when the best is
    unique (the running maximum of :func:`_row_max`, which keeps the first of equal values;
    the same ties)."""
    n = q.shape[1] - lo if n < 0 else n
    m = q[k, lo]
    count, first = 1, lo
    for a in range(lo + 1, lo + n):
        x = q[k, a]
        if x > m:
            m, count, first = x, 1, a
        elif x == m:
            count += 1
    if count == 1:
        return first
    target = _minimum(np.floor(u_tie * float(count)), count - 1.0)
    seen = 0
    for a in range(lo, lo + n):
        if q[k, a] == m:
            if float(seen) == target:
                return a
            seen += 1
    return lo + n - 1


@jit
def _local_action(q, k, p_greedy, u_greedy, u_random, u_tie, lo, n):
    """The local action ``l_k`` of firing rule ``k`` that eqs. (3)-(4) combine, chosen
    epsilon-greedy (docs/model.md §4.1) among the columns ``lo:lo + n`` of ``q``: its best column
    (:func:`_pick`, a tie broken by ``u_tie``) if ``u_greedy < p_greedy``, else the column ``lo
    + floor(u_random n)``. The tabular learner (docs/model.md §8.5) chooses its cell's action
    with it (``k`` the cell), the FQL loops every rule's through :func:`_local_actions`."""
    if u_greedy < p_greedy:
        return _pick(q, k, u_tie, lo, n)
    return lo + min(np.int64(u_random * n), n - 1)


@jit_inline
def _local_actions(q, rules, r, u, first, p_greedy, lo, n, out):
    """:func:`_local_action` of the ``r`` firing rules ``rules`` on one table (the columns
    ``lo:lo + n``), into ``out``. The table's uniforms are ``u[first:first + 3 r]``: ``r``
    explore-or-not, ``r`` random action, ``r`` tie-break, in the order of docs/model.md §4.1
    (``first`` 0 for the lengths or pairs, ``3 r`` for the second table's durations or
    laterals)."""
    for c in range(r):
        out[c] = _local_action(q, rules[c], p_greedy, u[first + c], u[first + r + c],
                               u[first + 2 * r + c], lo, n)


@jit
def _step(x_rob, x_obs, s, v, size, duration=DT, band_step=False):
    """:func:`fql.model.env.step_physics` of one episode and one step of ``duration`` s, eq.
    (8)'s band in units of ``v * DT`` or, with ``band_step``, of ``v T``: ``(x_rob', x_obs',
    reward, outcome)``."""
    x_rob_new = x_rob + s
    x_obs_new = x_obs - v * duration
    far_side = x_obs_new + size
    if x_obs_new <= x_rob:
        return x_rob_new, x_obs_new, R_CRASH, CRASH_STANCE
    if x_rob_new > far_side:
        return x_rob_new, x_obs_new, R_SUCCESS, SUCCESS
    if x_rob_new >= x_obs_new:
        return x_rob_new, x_obs_new, R_CRASH, CRASH_LANDING
    return x_rob_new, x_obs_new, _band(x_obs_new - x_rob_new, _unit(v, duration, band_step)), RUNNING


@jit
def covers_during(px, py, x_near, x_far, size, y_low, y_high, v_near, v_far, v_lat, duration):
    """The stance rule of :func:`fql.model.env.walkway_physics` for one foot and one obstacle:
    whether the obstacle covers ``(px, py)`` at some instant of a step (docs/model.md §9.3).

    At time ``t`` in ``[0, duration]`` the obstacle's ``x`` extent is ``[x_near - v_near t,
    x_far - v_far t + size]`` and its ``y`` extent ``[y_low + v_lat t, y_high + v_lat t]``. The
    world's obstacle has ``x_near = x_far = x_obs`` and ``v_near = v_far = v``; a planner passes
    ``v_near >= v_far`` for the union of the obstacles its velocity margin allows. Both ends of
    the ``x`` extent only decrease and the near one never overtakes the far one, so ``px`` is
    inside it during one closed interval of time, which meets a part ``[a, b]`` of the step iff
    ``x_near - v_near b <= px <= (x_far - v_far a) + size``; ``[a, b]`` is the part of the step
    at which ``py`` is inside the ``y`` extent (the whole step with ``v_lat = 0``)."""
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
    """The landing rules of :func:`fql.model.env.walkway_physics` once the stance foot was safe,
    for a landing at ``(qx, qy)`` among obstacles (arrays) at their end-of-step positions (the
    world's: ``near_new = far_new = x_obs'``): ``CRASH_LANDING`` inside one (``near_new <= qx
    <= far_new + size``, ``y_low_new <= qy <= y_high_new``), ``OFF_WALKWAY``, ``SUCCESS`` beyond
    every far side (``qx > far_new + size``), else ``RUNNING``."""
    beyond = True
    for i in range(near_new.size):
        far_side = far_new[i] + size[i]
        if not qx > far_side:
            beyond = False
            if qx >= near_new[i] and y_low_new[i] <= qy and qy <= y_high_new[i]:
                return CRASH_LANDING
    if qy < -half_walkway or qy > half_walkway:
        return OFF_WALKWAY
    return SUCCESS if beyond else RUNNING


@jit
def _any_set(world):
    """Whether any rule switch of ``world`` (:func:`world_flags`) is on."""
    for i in range(world.size):
        if world[i] != 0:
            return True
    return False


@jit
def _unit(v, duration, band_step):
    """The unit of eq. (8)'s band (m): ``v * DT``, or ``v T`` with ``band_step``."""
    return v * duration if band_step else v * DT


@jit
def _band(gap, unit):
    """Eq. (8) on ``gap`` (m) in units of ``unit`` (m, :func:`_unit`): 0, +1 or -1."""
    if gap >= READY_HIGH * unit:
        return R_FAR
    if gap >= READY_LOW * unit:
        return R_READY
    return R_CLOSE


@jit
def _point_reward(point, x_rear, x_rob, x_rob_new, x_obs, x_obs_new, size, unit, band_before):
    """Eqs. (8)-(9) at the point ``point`` of the robot (1: the rear foot, 2: the body; docs/
    model.md §7.20) for a step that did not crash: eq. (8) on the gap from the point to the near
    side while the point is before it, else -2 over the obstacle and +2 beyond (as
    :func:`fql.model.env.step_physics`)."""
    if point == 1:
        after, before = x_rob, x_rear
    else:
        after, before = 0.5 * (x_rob + x_rob_new), 0.5 * (x_rear + x_rob)
    if after < x_obs_new:
        return _band(x_obs - before if band_before else x_obs_new - after, unit)
    if after <= x_obs_new + size:
        return R_CRASH
    return R_SUCCESS


@jit
def _counter_uniform(key, index):
    """:func:`fql.runtime.seeding.counter_uniforms` of one counter (``key``, ``index``: uint64)."""
    z = key + (index + np.uint64(1)) * np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@jit
def _d_obs(x_rob, x_obs, size, far):
    """The observed d_obs (m): front foot to the near side, or to the far side with ``far``."""
    if far:
        return (x_obs + size) - x_rob
    return x_obs - x_rob


@jit
def _velocity(base, u, noise):
    """Training velocity of one second: the base, or ``max(base + U[-a, a], 0)`` with noise."""
    if noise > 0.0:
        return _maximum(base + noise * (2.0 * u - 1.0), 0.0)
    return base


@jit
def _schedule(start, final, has_final, episode, episodes):
    """:func:`fql.model.config._schedule` of one episode index."""
    if not has_final:
        return start
    frac = _minimum(1.0, float(episode) / max(episodes - 1, 1))
    return start + (final - start) * frac


@jit
def _ended(outcome, n_steps, max_steps):
    """Whether a step that brought its episode to ``n_steps`` steps ended it: ``(terminal,
    truncated)``, terminal on any outcome but ``RUNNING``, truncated by the step cap
    (docs/model.md §1.5) otherwise (as :meth:`fql.model.env.BatchEpisodes._truncated`)."""
    terminal = outcome != RUNNING
    return terminal, not terminal and n_steps >= max_steps


# -- FQL training ----------------------------------------------------------------------------
@jit
def _fql_run(u, state, count, q, trace, touched, marked, td_sum, td_cnt, snaps, actions, fis, cv,
             cd, learner, flags, episodes, max_steps, every, size, world, timing, sizes_ep,
             given):
    """The loop of :func:`fql_run`. ``world``: the rule switches of :func:`world_flags`
    (docs/model.md §7: the first v_obs, the per-step training velocity, d_obs to the far side,
    v_obs as the change of d_obs, eq. (8) before the step, triangular end sets; the same
    draws), or ``None`` for the default world; ``timing``: the duration output of
    :func:`duration_arrays`, or ``None`` for 1-s steps. For a ``None`` numba compiles a version
    of its own in which every switch is the constant ``False`` (and every step lasts the
    constant ``DT``) and its branches are folded away, as fast as a loop written without
    them. ``sizes_ep``: the obstacle size (m) of every episode when the world trains one agent
    for all sizes (``W_ALL_SIZES``); ``given``: ``None`` for training, or, for learning during
    a test (docs/model.md §7.22), ``(velocities (E, max_steps + 1), outcomes (E,))``: episode
    ``e``'s velocity of step ``k`` is ``velocities[e, k]`` (column 0: the second before the
    first step) and its outcome code is written to ``outcomes[e]``."""
    n_a = actions.size
    p0, p1, b0, b1 = learner[0], learner[1], learner[2], learner[3]
    gamma, decay, lo, hi, noise, d0 = (learner[4], learner[5], learner[6], learner[7],
                                       learner[8], learner[9])
    has_p, has_b, traces, bootstrap, current = flags[0], flags[1], flags[2], flags[3], flags[4]
    sparse = flags[5]
    if world is None:  # the default world: every switch off, known when compiling
        start_zero = per_step = far = gap = band_before = triangles = all_sizes = False
        point = 0
    else:
        start_zero = world[W_START_ZERO] != 0
        per_step = world[W_STEP_VELOCITY] != 0
        far = world[W_FAR_SIDE] != 0
        gap = world[W_GAP] != 0
        band_before = world[W_BAND_BEFORE] != 0
        triangles = world[W_TRIANGLES] != 0
        all_sizes = world[W_ALL_SIZES] != 0
        point = world[W_POINT]
    if timing is None:  # 1-s steps, one table of the step lengths: known when compiling
        two = band_step = False
        n_t = 0
    else:
        out_t = timing[0]  # s: the duration of each column of the duration table
        two = timing[1][0] != 0  # two tables: the lengths (columns 0..n_a-1), the durations
        band_step = timing[1][1] != 0
        n_t = out_t.size if two else 0
    k_vel = 6 * N_FIRE if two else 3 * N_FIRE  # the step's velocity uniform
    n_blocks = snaps.shape[0]
    rules = np.empty(N_FIRE, dtype=np.int64)
    alpha = np.empty(N_FIRE)
    local = np.empty(N_FIRE, dtype=np.int64)
    local_t = np.empty(N_FIRE, dtype=np.int64)  # the duration table's choices (two tables)
    rules2 = np.empty(N_FIRE, dtype=np.int64)
    alpha2 = np.empty(N_FIRE)
    x_rob, x_obs, base, v_obs, x_rear = state[0], state[1], state[2], state[3], state[4]
    n_steps, episode, total, n_touched = count[0], count[1], count[2], count[3]
    t = 0
    fired = False  # rules and alpha already hold the firing of the current state
    while t < u.shape[0] and episode < episodes:
        ut = u[t]
        t += 1
        if all_sizes:  # this episode's obstacle
            size = sizes_ep[episode]
        p_greedy = _schedule(p0, p1, has_p, episode, episodes)
        beta = _schedule(b0, b1, has_b, episode, episodes)
        if not fired:
            d_obs = _d_obs(x_rob, x_obs, size, far)
            if triangles:
                _fire_ends(d_obs, v_obs, fis, cv, cd, rules, alpha)
            else:
                _fire(d_obs, v_obs, fis, cv, cd, rules, alpha)
        # epsilon-greedy local actions (per table), then eqs. (3) and (4), summed in rule order
        _local_actions(q, rules, N_FIRE, ut, 0, p_greedy, 0, n_a, local)
        if two:
            _local_actions(q, rules, N_FIRE, ut, 3 * N_FIRE, p_greedy, n_a, n_t, local_t)
        y = alpha[0] * actions[local[0]]
        big_q = alpha[0] * q[rules[0], local[0]]
        for c in range(1, N_FIRE):
            y += alpha[c] * actions[local[c]]  # eq. (3)
            big_q += alpha[c] * q[rules[c], local[c]]  # eq. (4)
        if triangles:  # the strengths may sum to < 1: at least the shortest step
            y = _maximum(y, STEP_MIN)
        duration = DT
        if timing is not None:  # eq. (3) for the duration: 1 + sum_k alpha_k (T_k - 1)
            chosen = local_t if two else local
            first = n_a if two else 0
            dt = alpha[0] * (out_t[chosen[0] - first] - DT)
            for c in range(1, N_FIRE):
                dt += alpha[c] * (out_t[chosen[c] - first] - DT)
            duration = DT + dt
            if two:  # the mean of the two tables' eq. (4)
                q_t = alpha[0] * q[rules[0], local_t[0]]
                for c in range(1, N_FIRE):
                    q_t += alpha[c] * q[rules[c], local_t[c]]
                big_q = 0.5 * (big_q + q_t)
        if given is not None:  # the test's velocity of this step
            drawn = given[0][episode, n_steps + 1]
        elif per_step:  # redrawn from U[lo, hi] every step
            drawn = lo + (hi - lo) * ut[k_vel]
        else:
            drawn = _velocity(base, ut[k_vel], noise)
        v = v_obs if current else drawn  # velocity during the step
        d_before = _d_obs(x_rob, x_obs, size, far)
        g_before = x_obs - x_rob  # the gap before the step (eq. 8 with band_before)
        x_front, x_obs_before = x_rob, x_obs
        x_rob, x_obs, reward, outcome = _step(x_rob, x_obs, y, v, size, duration, band_step)
        if band_before and outcome == RUNNING:
            reward = _band(g_before, _unit(v, duration, band_step))
        if point != 0 and (outcome == RUNNING or outcome == SUCCESS):  # eqs. (8)-(9) at the point
            reward = _point_reward(point, x_rear, x_front, x_rob, x_obs_before, x_obs, size,
                                   _unit(v, duration, band_step), band_before)
        x_rear = x_front
        # v_obs after the step: the draw, or the change of d_obs over the step per its duration
        v_obs = (d_before - _d_obs(x_rob, x_obs, size, far)) / duration if gap else drawn
        n_steps += 1
        terminal, truncated = _ended(outcome, n_steps, max_steps)
        # V(t+1) (eq. 6) from the state before any reset; 0 at a terminal state (no bootstrap)
        if terminal and not bootstrap:
            v_next = 0.0
        else:
            d_obs = _d_obs(x_rob, x_obs, size, far)
            if triangles:
                _fire_ends(d_obs, v_obs, fis, cv, cd, rules2, alpha2)
            else:
                _fire(d_obs, v_obs, fis, cv, cd, rules2, alpha2)
            if two:
                v_next = 0.5 * (_value(q, rules2, alpha2, 0, n_a)
                                + _value(q, rules2, alpha2, n_a, n_t))
            else:
                v_next = _value(q, rules2, alpha2)
        if terminal or truncated:
            base = lo + (hi - lo) * ut[k_vel + 1]
            if given is not None:  # the test's outcome, and the next test episode's start
                given[1][episode] = outcome
                v_obs = given[0][min(episode + 1, given[0].shape[0] - 1), 0]
            elif per_step:
                v_obs = lo + (hi - lo) * ut[k_vel + 2]
            else:
                v_obs = _velocity(base, ut[k_vel + 2], noise)
            if start_zero:
                v_obs = 0.0
            x_rob, x_obs, n_steps, x_rear = 0.0, d0, 0, 0.0
        td = reward + gamma * v_next - big_q
        dq = beta * td  # eq. (5), one for every table
        if not traces:
            for c in range(N_FIRE):
                q[rules[c], local[c]] += dq * alpha[c]  # eq. (7)
            if two:
                for c in range(N_FIRE):
                    q[rules[c], local_t[c]] += dq * alpha[c]
        elif not sparse:  # eq. (7) with traces: e <- gamma lambda e; e[chosen] += alpha; q += dQ e
            for k in range(q.shape[0]):
                for a in range(q.shape[1]):
                    trace[k, a] *= decay
            for c in range(N_FIRE):
                trace[rules[c], local[c]] += alpha[c]
            if two:
                for c in range(N_FIRE):
                    trace[rules[c], local_t[c]] += alpha[c]
            for k in range(q.shape[0]):
                for a in range(q.shape[1]):
                    q[k, a] += dq * trace[k, a]
        else:  # the same on the cells chosen in this episode: the others have e = 0 exactly,
            # and q + dQ 0 = q for every q but -0.0 (never met unless q_init is -0.0)
            width = q.shape[1]
            for j in range(n_touched):
                k, a = touched[j] // width, touched[j] % width
                trace[k, a] *= decay
            for part in range(2 if two else 1):
                for c in range(N_FIRE):
                    col = local_t[c] if part == 1 else local[c]
                    cell = rules[c] * width + col
                    if not marked[cell]:
                        marked[cell] = True
                        touched[n_touched] = cell
                        n_touched += 1
                    trace[rules[c], col] += alpha[c]
            for j in range(n_touched):
                k, a = touched[j] // width, touched[j] % width
                q[k, a] += dq * trace[k, a]
        if every > 0:
            block = min(episode // every, n_blocks - 1)
            td_sum[block] += abs(td)
            td_cnt[block] += 1.0
        total += 1
        fired = not (terminal or truncated)  # the next state's firing is rules2, alpha2
        if fired:
            rules, rules2 = rules2, rules
            alpha, alpha2 = alpha2, alpha
        else:
            if traces and not sparse:
                trace[:, :] = 0.0
            elif traces:
                for j in range(n_touched):
                    trace[touched[j] // q.shape[1], touched[j] % q.shape[1]] = 0.0
                    marked[touched[j]] = False
                n_touched = 0
            episode += 1
            if every > 0 and episode % every == 0:
                snaps[episode // every - 1] = q
    state[0], state[1], state[2], state[3], state[4] = x_rob, x_obs, base, v_obs, x_rear
    count[0], count[1], count[2], count[3] = n_steps, episode, total, n_touched
    return t


@jit
def fql_run(u, state, count, q, trace, touched, marked, td_sum, td_cnt, snaps, actions, fis, cv,
            cd, learner, flags, episodes, max_steps, every, size, world, timing, sizes_ep, given):
    """Train one agent over the block of draws ``u (T, K)``; resumable.

    ``state`` = ``[x_rob, x_obs, base, v_obs, x_rear]`` (m, m, m/s, m/s, m), ``count`` = ``[steps in the
    episode, episodes done, steps done, cells in touched]``; ``q`` (rules, q_width): one table
    whose column ``a`` is the step length ``actions[a]`` (m), or two side by side (the lengths
    ``actions``, then the durations); ``trace`` (as ``q``), ``touched`` (the flat cells chosen
    in this episode, in order) and ``marked`` (rules x q_width: chosen in this episode) carry
    the eligibility traces over; ``learner`` = ``[p_greedy, p_greedy_final, beta, beta_final,
    gamma, gamma lambda, train_v_low, train_v_high, train_noise, initial_distance]``; ``flags``
    = ``[has p_greedy_final, has beta_final, traces, terminal_bootstrap, v_obs current]``;
    ``world`` = the rule switches of :func:`world_flags`, ``timing`` = the duration output of
    :func:`duration_arrays` or ``None`` (the loop :func:`_fql_run` compiled for
    ``world=None`` and for ``timing=None``, so that the default world's speed does not pay for
    the switches nor the 1-s loop for the durations). ``K`` = ``3 R + 3`` uniforms per step,
    ``6 R + 3`` with two tables. ``sizes_ep`` and ``given``: as in :func:`_fql_run` (one
    agent for all sizes; learning during a test). Returns the number of rows of ``u`` used
    (stops when the agent has trained ``episodes`` episodes or at the end of the block).
    """
    if _any_set(world):
        return _fql_run(u, state, count, q, trace, touched, marked, td_sum, td_cnt, snaps,
                        actions, fis, cv, cd, learner, flags, episodes, max_steps, every, size,
                        world, timing, sizes_ep, given)
    return _fql_run(u, state, count, q, trace, touched, marked, td_sum, td_cnt, snaps, actions,
                    fis, cv, cd, learner, flags, episodes, max_steps, every, size, None, timing,
                    sizes_ep, given)


# the rule switches of the world, one integer each in ``world`` (docs/model.md §7)
W_START_ZERO = 0  # v_obs_start == "zero": v_obs = 0 before the first step
W_STEP_VELOCITY = 1  # train_velocity == "step": U[low, high] redrawn every step in training
W_FAR_SIDE = 2  # d_obs_side == "far": d_obs is measured to the obstacle's far side
W_GAP = 3  # v_obs_mode == "gap": v_obs = the change of d_obs over the step just past / its T
W_BAND_BEFORE = 4  # band_at == "before": eq. (8) on the gap before the step
W_TRIANGLES = 5  # set_ends == "triangles": end sets fall to 0 one spacing beyond the ends
W_POINT = 6  # reward_point: 0 the front foot, 1 the rear foot, 2 the body (eqs. 8-9)
W_ALL_SIZES = 7  # train_sizes == "all": one agent trained over every size, drawn per episode
N_WORLD = 8


def world_flags(config: FQLConfig) -> np.ndarray:
    """The rule switches of ``config`` as the integer array ``world`` of the compiled runners."""
    world = np.zeros(N_WORLD, dtype=np.int64)
    world[W_START_ZERO] = config.v_obs_start == "zero"
    world[W_STEP_VELOCITY] = config.train_velocity == "step"
    world[W_FAR_SIDE] = config.d_obs_side == "far"
    world[W_GAP] = config.v_obs_mode == "gap"
    world[W_BAND_BEFORE] = config.band_at == "before"
    world[W_TRIANGLES] = config.set_ends == "triangles"
    world[W_POINT] = ("front", "rear", "body").index(config.reward_point)
    world[W_ALL_SIZES] = config.train_sizes == "all"
    return world


def fis_arrays(rule_base: RuleBase) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``[v_low, v_inv_width, v_uniform, d_low, d_inv_width, d_uniform]`` and the centres."""
    pv, pd_ = rule_base.partitions
    fis = np.array([pv._low, pv._inv_width, float(pv._uniform),
                    pd_._low, pd_._inv_width, float(pd_._uniform)])
    return fis, pv.centres, pd_.centres


def duration_arrays(config: FQLConfig) -> tuple[np.ndarray, np.ndarray] | None:
    """The duration output of ``config`` for the compiled loops: ``None`` with 1-s steps, else
    ``(durations, [two tables, band in units of v T])``, ``durations`` (s) those of the columns
    of the duration table (the pairs' durations, or the candidates with two tables)."""
    if not config.with_durations:
        return None
    from fql.model.agent import column_outputs

    durations = column_outputs(config)[1]
    return durations, np.array([config.two_tables, config.band_unit == "step"], dtype=np.int64)


def train_compiled(config: FQLConfig, sizes: np.ndarray, seed_indices: np.ndarray,
                   snapshot_every: int | None = None,
                   generators: list[np.random.Generator] | None = None) -> dict[str, np.ndarray]:
    """Train agents ``(sizes[i], seed_indices[i])`` one after the other on this core.

    Inputs are checked by the caller (:func:`fql.model.train.train_batch`). Returns ``q (n,
    rules, W)`` (``W = config.q_width``), ``snapshots (n_snap, n, rules, W)`` (``n_snap = 0``
    without ``snapshot_every``), ``td_sum`` and ``td_cnt (n_blocks, n)`` and ``steps (n,)``.
    """
    from fql.model.agent import column_outputs, rule_base_for

    rb = rule_base_for(config)
    if rb.n_firing != N_FIRE:
        raise ValueError(f"rule base fires {rb.n_firing} rules: the compiled loop handles {N_FIRE}")
    fis, cv, cd = fis_arrays(rb)
    actions = column_outputs(config)[0]  # m: the length of each column of the first table
    n, n_rules, width = len(sizes), rb.n_rules, config.q_width
    every = int(snapshot_every or 0)
    n_blocks = config.episodes // every if every else 0
    learner, flags = learner_arrays(config)
    q_all = np.full((n, n_rules, width), config.q_init)
    snaps = np.zeros((n_blocks, n, n_rules, width))
    td_sum = np.zeros((max(n_blocks, 1), n))
    td_cnt = np.zeros((max(n_blocks, 1), n))
    steps = np.zeros(n, dtype=np.int64)
    trace = np.zeros((n_rules, width))
    touched = np.zeros(n_rules * width, dtype=np.int64)
    marked = np.zeros(n_rules * width, dtype=np.bool_)
    block = np.empty((BLOCK_STEPS, draws_per_step(config)))
    world = world_flags(config)
    timing = duration_arrays(config)
    velocity = training_velocity(config.train_v_low, config.train_v_high, config.train_noise,
                                 config.train_velocity == "step")
    all_sizes = config.train_sizes == "all"
    for i in range(n):
        g = generators[i] if generators is not None else agent_generator(
            config.seed, 0.0 if all_sizes else float(sizes[i]), int(seed_indices[i]))
        sizes_ep = episode_sizes(config.seed, int(seed_indices[i]), config.episodes,
                                 MAX_OBSTACLE_SIZE) if all_sizes else np.zeros(1)
        first = g.random(2)
        base = velocity.episode_base(first[:1], np.zeros(1, dtype=np.int64))
        v_obs = velocity.step_velocity(base, first[1:])
        if config.v_obs_start == "zero":
            v_obs[:] = 0.0
        state = np.array([0.0, config.initial_distance, base[0], v_obs[0], 0.0])
        count = np.zeros(4, dtype=np.int64)
        trace[:] = 0.0
        marked[:] = False
        snap_i = np.zeros((n_blocks, n_rules, width))
        tds, tdc = np.zeros(max(n_blocks, 1)), np.zeros(max(n_blocks, 1))
        while count[1] < config.episodes:
            g.random(out=block)
            fql_run(block, state, count, q_all[i], trace, touched, marked, tds, tdc, snap_i,
                    actions, fis, cv, cd, learner, flags, config.episodes, config.max_steps,
                    every, float(sizes[i]), world, timing, sizes_ep, None)
        snaps[:, i] = snap_i
        td_sum[:, i], td_cnt[:, i] = tds, tdc
        steps[i] = count[2]
    return {"q": q_all, "snapshots": snaps, "td_sum": td_sum, "td_cnt": td_cnt, "steps": steps}


def learner_arrays(config: FQLConfig) -> tuple[np.ndarray, np.ndarray]:
    """The ``learner`` and ``flags`` arrays of :func:`fql_run` for ``config``."""
    learner = np.array([config.p_greedy, config.p_greedy_final or 0.0, config.beta,
                        config.beta_final or 0.0, config.gamma,
                        config.gamma * config.trace_lambda, config.train_v_low,
                        config.train_v_high, config.train_noise, config.initial_distance])
    flags = np.array([config.p_greedy_final is not None, config.beta_final is not None,
                      config.trace_lambda > 0, config.terminal_bootstrap,
                      config.v_obs_mode == "current",
                      not (config.q_init == 0.0 and math.copysign(1.0, config.q_init) < 0)])
    return learner, flags


def learn_on_test_compiled(config: FQLConfig, q: np.ndarray, size: float, velocities: np.ndarray,
                           generator: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Learning during a test (docs/model.md §7.22): the training loop of one agent, from its
    table ``q (rules, A)``, over the test episodes whose velocities are the rows of
    ``velocities (E, max_steps + 1)`` (m/s; column 0 the second before the first step), drawing
    from ``generator`` in the training order (two uniforms for the start, ``3 R + 3`` per step;
    the velocity ones unused). The schedules
    of ``p_greedy`` and ``beta`` stay at their final values. Returns the table after the test
    and every episode's outcome code ``(E,)``. Inputs are checked by the caller
    (:func:`fql.model.train.learn_on_test`)."""
    from fql.model.agent import column_outputs, rule_base_for

    rb = rule_base_for(config)
    fis, cv, cd = fis_arrays(rb)
    actions = column_outputs(config)[0]
    learner, flags = learner_arrays(config)
    learner[0] = learner[1] if flags[0] else learner[0]  # the final exploration and rate
    learner[2] = learner[3] if flags[1] else learner[2]
    flags[0] = flags[1] = False
    v = np.ascontiguousarray(velocities, dtype=float)
    n_ep = v.shape[0]
    out = np.zeros(n_ep, dtype=np.int64)
    q = np.array(q, dtype=float)
    width = q.shape[1]
    trace = np.zeros_like(q)
    touched = np.zeros(q.size, dtype=np.int64)
    marked = np.zeros(q.size, dtype=np.bool_)
    v_obs = 0.0 if config.v_obs_start == "zero" else v[0, 0]
    state = np.array([0.0, config.initial_distance, 0.0, v_obs, 0.0])
    count = np.zeros(4, dtype=np.int64)
    none = np.zeros((0, q.shape[0], width))
    tds, tdc = np.zeros(1), np.zeros(1)
    block = np.empty((BLOCK_STEPS, draws_per_step(config)))
    world = world_flags(config)
    world[W_ALL_SIZES] = 0  # the test's obstacle is the one given
    generator.random(2)  # the start's two uniforms, as in training (unused: the test's start)
    while count[1] < n_ep:
        generator.random(out=block)
        fql_run(block, state, count, q, trace, touched, marked, tds, tdc, none, actions, fis, cv,
                cd, learner, flags, n_ep, config.max_steps, 0, float(size), world,
                duration_arrays(config), np.zeros(1), (v, out))
    return q, out


# -- FQL training on the walkway (docs/model.md §9.9) ---------------------------------------
@jit
def _fire3(v_obs, d_obs, lat, fis, cv, cd, cy, n_inputs, rules, alpha):
    """:meth:`fql.model.fis.RuleBase.fire_columns` of ``(v_obs, d_obs[, lat])``: the ``2 **
    n_inputs`` firing rules (ascending) and strengths, products in input order."""
    iv, wv = _bracket(v_obs, fis[0], fis[1], cv, fis[2] != 0.0)
    jd, wd = _bracket(d_obs, fis[3], fis[4], cd, fis[5] != 0.0)
    n_d = cd.size
    mv0, md0 = 1.0 - wv, 1.0 - wd
    if n_inputs == 2:
        base = iv * n_d + jd
        rules[0], rules[1], rules[2], rules[3] = base, base + 1, base + n_d, base + n_d + 1
        alpha[0], alpha[1], alpha[2], alpha[3] = mv0 * md0, mv0 * wd, wv * md0, wv * wd
        return
    ky, wy = _bracket(lat, fis[6], fis[7], cy, fis[8] != 0.0)
    n_y = cy.size
    my0 = 1.0 - wy
    base = (iv * n_d + jd) * n_y + ky
    for c in range(8):
        bv, bd, by = c >> 2, (c >> 1) & 1, c & 1
        rules[c] = base + bv * n_d * n_y + bd * n_y + by
        m = (wv if bv else mv0) * (wd if bd else md0)
        alpha[c] = m * (wy if by else my0)


@jit
def _value_r(q, rules, alpha, lo, n):
    """Eq. (6) over ``rules.size`` firing rules, summed in rule order."""
    v = alpha[0] * _row_max(q, rules[0], lo, n)
    for c in range(1, rules.size):
        v += alpha[c] * _row_max(q, rules[c], lo, n)
    return v


@jit
def _walk_observe(x_rob, y_st, y_sw, side, x_obs, size, y_low, y_high, v_step):
    """The walkway's observation of one walk with one obstacle (as
    :class:`fql.model.env.BatchWalkwayEnv`): ``(d_obs, v_obs, lateral offset)``."""
    lo = y_st if y_st <= y_sw else y_sw
    hi = y_sw if y_st <= y_sw else y_st
    ahead = x_obs + size > x_rob
    if ahead and y_low <= hi and y_high >= lo:
        d_obs, v_obs = x_obs - x_rob, v_step
    else:
        d_obs, v_obs = NO_OBSTACLE_GAP, 0.0
    lat = side * (((y_low + y_high) / 2.0) - y_st) if ahead else 0.0
    return d_obs, v_obs, lat


@jit
def _walk_step(x_rob, y_st, side, x_obs, y_low, y_high, s, e, v, size, half):
    """:func:`fql.model.env.walkway_physics` of one walk, one obstacle still in ``y`` and a
    step of ``DT``: ``(x_land, y_land, x_obs', reward, outcome)``."""
    x_land = x_rob + s
    y_land = y_st + side * (STANCE_WIDTH + e)
    x_new = x_obs - v * DT
    if y_low <= y_st and y_st <= y_high and x_new <= x_rob and x_rob <= x_obs + size:
        return x_land, y_land, x_new, R_CRASH, CRASH_STANCE
    beyond = x_land > x_new + size
    if not beyond and x_land >= x_new and y_low <= y_land and y_land <= y_high:
        return x_land, y_land, x_new, R_CRASH, CRASH_LANDING
    if y_land < -half or y_land > half:
        return x_land, y_land, x_new, R_CRASH, OFF_WALKWAY
    if beyond:
        return x_land, y_land, x_new, R_SUCCESS, SUCCESS
    lo = y_st if y_st <= y_land else y_land
    hi = y_land if y_st <= y_land else y_st
    gap = x_new - x_land
    if gap > 0 and y_low <= hi and y_high >= lo:
        return x_land, y_land, x_new, _band(gap, v * DT), RUNNING
    return x_land, y_land, x_new, R_FAR, RUNNING


@jit
def walk_run(u, state, count, q, td_sum, td_cnt, snaps, lengths, seconds, n_s, two, fis, cv, cd,
             cy, n_inputs, learner, flags, episodes, max_steps, every, size, scene):
    """Train one agent on the walkway over the block of draws ``u (T, K)``; resumable: the
    loop of :func:`fql.model.train.train_batch_numpy` for a configuration on the walkway, one
    obstacle of length ``size`` (m) and lateral extent ``scene = [y_low, y_high, walkway / 2]``
    (m), bit for bit (the same draws in the same order, the same floating-point operations).

    ``state`` = ``[x_rob, y_stance, y_swing, side, x_obs, base, v_obs]``, ``count`` = ``[steps
    in the episode, episodes done, steps done]``; ``q (rules, q_width)``: one table of
    (length, lateral) pairs (columns ``lengths``, ``seconds``: m, m) or with ``two`` the lengths
    (``n_s`` columns) then the laterals ``seconds``; ``fis`` the partitions of the ``n_inputs``
    inputs (``cy`` the lateral centres); ``learner`` and ``flags`` as :func:`fql_run`'s.
    Returns the number of rows of ``u`` used."""
    r_n = 2 ** n_inputs
    p0, p1, b0, b1 = learner[0], learner[1], learner[2], learner[3]
    gamma, lo, hi, noise, d0 = learner[4], learner[6], learner[7], learner[8], learner[9]
    has_p, has_b, bootstrap = flags[0], flags[1], flags[3]
    y_low, y_high, half = scene[0], scene[1], scene[2]
    n_w = q.shape[1]
    n_t = n_w - n_s if two else 0
    k_vel = 6 * r_n if two else 3 * r_n
    n_blocks = snaps.shape[0]
    rules = np.empty(r_n, dtype=np.int64)
    alpha = np.empty(r_n)
    local = np.empty(r_n, dtype=np.int64)
    local_t = np.empty(r_n, dtype=np.int64)
    rules2 = np.empty(r_n, dtype=np.int64)
    alpha2 = np.empty(r_n)
    x_rob, y_st, y_sw, side, x_obs, base, v_step = (state[0], state[1], state[2], state[3],
                                                   state[4], state[5], state[6])
    n_steps, episode, total = count[0], count[1], count[2]
    t = 0
    fired = False
    while t < u.shape[0] and episode < episodes:
        ut = u[t]
        t += 1
        p_greedy = _schedule(p0, p1, has_p, episode, episodes)
        beta = _schedule(b0, b1, has_b, episode, episodes)
        if not fired:
            d_obs, v_obs, lat = _walk_observe(x_rob, y_st, y_sw, side, x_obs, size, y_low,
                                              y_high, v_step)
            _fire3(v_obs, d_obs, lat, fis, cv, cd, cy, n_inputs, rules, alpha)
        _local_actions(q, rules, r_n, ut, 0, p_greedy, 0, n_s if two else n_w, local)
        if two:
            _local_actions(q, rules, r_n, ut, 3 * r_n, p_greedy, n_s, n_t, local_t)
        chosen = local_t if two else local
        first = n_s if two else 0
        y = alpha[0] * lengths[local[0]]
        e = alpha[0] * seconds[chosen[0] - first]
        big_q = alpha[0] * q[rules[0], local[0]]
        for c in range(1, r_n):
            y += alpha[c] * lengths[local[c]]  # eq. (3)
            big_q += alpha[c] * q[rules[c], local[c]]  # eq. (4)
        for c in range(1, r_n):
            e += alpha[c] * seconds[chosen[c] - first]  # eq. (3) for the lateral placement
        if two:
            q_t = alpha[0] * q[rules[0], local_t[0]]
            for c in range(1, r_n):
                q_t += alpha[c] * q[rules[c], local_t[c]]
            big_q = 0.5 * (big_q + q_t)
        v_step = _velocity(base, ut[k_vel], noise)
        x_land, y_land, x_obs, reward, outcome = _walk_step(x_rob, y_st, side, x_obs, y_low,
                                                            y_high, y, e, v_step, size, half)
        y_sw, x_rob, y_st, side = y_st, x_land, y_land, -side
        n_steps += 1
        terminal, truncated = _ended(outcome, n_steps, max_steps)
        if terminal and not bootstrap:
            v_next = 0.0
        else:
            d_obs, v_obs, lat = _walk_observe(x_rob, y_st, y_sw, side, x_obs, size, y_low,
                                              y_high, v_step)
            _fire3(v_obs, d_obs, lat, fis, cv, cd, cy, n_inputs, rules2, alpha2)
            if two:
                v_next = 0.5 * (_value_r(q, rules2, alpha2, 0, n_s)
                                + _value_r(q, rules2, alpha2, n_s, n_t))
            else:
                v_next = _value_r(q, rules2, alpha2, 0, n_w)
        if terminal or truncated:
            base = lo + (hi - lo) * ut[k_vel + 1]
            v_step = _velocity(base, ut[k_vel + 2], noise)
            x_rob, y_st, y_sw, side, x_obs, n_steps = 0.0, START_Y, -START_Y, FIRST_SIDE, d0, 0
        td = reward + gamma * v_next - big_q
        dq = beta * td  # eq. (5)
        for c in range(r_n):
            q[rules[c], local[c]] += dq * alpha[c]  # eq. (7)
        if two:
            for c in range(r_n):
                q[rules[c], local_t[c]] += dq * alpha[c]
        if every > 0:
            block = min(episode // every, n_blocks - 1)
            td_sum[block] += abs(td)
            td_cnt[block] += 1.0
        total += 1
        fired = not (terminal or truncated)
        if fired:
            rules, rules2 = rules2, rules
            alpha, alpha2 = alpha2, alpha
        else:
            episode += 1
            if every > 0 and episode % every == 0:
                snaps[episode // every - 1] = q
    state[0], state[1], state[2], state[3] = x_rob, y_st, y_sw, side
    state[4], state[5], state[6] = x_obs, base, v_step
    count[0], count[1], count[2] = n_steps, episode, total
    return t


def train_walk_compiled(config: FQLConfig, sizes: np.ndarray, seed_indices: np.ndarray,
                        snapshot_every: int | None = None,
                        generators: list[np.random.Generator] | None = None
                        ) -> dict[str, np.ndarray]:
    """:func:`train_compiled` for a configuration on the walkway (docs/model.md §9.9): one
    obstacle of ``config.obstacle_width`` centred on the walkway, the agents one after the other
    on this core through :func:`walk_run`; the same results as
    :func:`fql.model.train.train_batch_numpy`, bit for bit."""
    from fql.model.agent import column_outputs, rule_base_for
    from fql.model.env import WALKWAY_WIDTH

    rb = rule_base_for(config)
    parts = rb.partitions
    fis = np.zeros(9)
    for j, part in enumerate(parts):
        fis[3 * j:3 * j + 3] = part._low, part._inv_width, float(part._uniform)
    cy = parts[2].centres if len(parts) == 3 else np.zeros(2)
    lengths, seconds = column_outputs(config)
    if not config.with_laterals:  # no lateral output: every placement is 0
        seconds = np.zeros_like(seconds)
    n, n_rules, width = len(sizes), rb.n_rules, config.q_width
    every = int(snapshot_every or 0)
    n_blocks = config.episodes // every if every else 0
    learner = np.array([config.p_greedy, config.p_greedy_final or 0.0, config.beta,
                        config.beta_final or 0.0, config.gamma, 0.0, config.train_v_low,
                        config.train_v_high, config.train_noise, config.initial_distance])
    flags = np.array([config.p_greedy_final is not None, config.beta_final is not None,
                      False, config.terminal_bootstrap, False, False])
    w = WALKWAY_WIDTH if config.obstacle_width is None else config.obstacle_width
    scene = np.array([0.0 - w / 2.0, 0.0 + w / 2.0, WALKWAY_WIDTH / 2.0])
    q_all = np.full((n, n_rules, width), config.q_init)
    snaps = np.zeros((n_blocks, n, n_rules, width))
    td_sum = np.zeros((max(n_blocks, 1), n))
    td_cnt = np.zeros((max(n_blocks, 1), n))
    steps = np.zeros(n, dtype=np.int64)
    block = np.empty((BLOCK_STEPS, draws_per_step(config)))
    velocity = training_velocity(config.train_v_low, config.train_v_high, config.train_noise)
    for i in range(n):
        g = generators[i] if generators is not None else agent_generator(
            config.seed, float(sizes[i]), int(seed_indices[i]))
        first = g.random(2)
        base = velocity.episode_base(first[:1], np.zeros(1, dtype=np.int64))
        v_step = velocity.step_velocity(base, first[1:])
        state = np.array([0.0, START_Y, -START_Y, FIRST_SIDE,
                          config.initial_distance, base[0], v_step[0]])
        count = np.zeros(3, dtype=np.int64)
        snap_i = np.zeros((n_blocks, n_rules, width))
        tds, tdc = np.zeros(max(n_blocks, 1)), np.zeros(max(n_blocks, 1))
        while count[1] < config.episodes:
            g.random(out=block)
            walk_run(block, state, count, q_all[i], tds, tdc, snap_i, lengths, seconds,
                     len(config.actions), config.two_tables, fis, parts[0].centres,
                     parts[1].centres, cy, len(parts), learner, flags, config.episodes,
                     config.max_steps, every, float(sizes[i]), scene)
        snaps[:, i] = snap_i
        td_sum[:, i], td_cnt[:, i] = tds, tdc
        steps[i] = count[2]
    return {"q": q_all, "snapshots": snaps, "td_sum": td_sum, "td_cnt": td_cnt, "steps": steps}


def draws_per_step(config: FQLConfig) -> int:
    """Uniforms per agent and step (docs/model.md §4.1): three per firing rule and table, then
    the step's velocity and two for the next episode's start."""
    return (6 if config.two_tables else 3) * config.n_firing + 3


# -- greedy evaluation -----------------------------------------------------------------------
@jit
def _greedy_episode(tables, tables_t, r, size, base, v_obs, amplitude, u, redrawn, fis, cv, cd,
                    initial_distance, max_steps, current, world, rules, alpha, explore, actions,
                    key, e):
    """One greedy episode of row ``r`` of ``tables (n, rules)`` (step lengths, m) and, unless
    ``None``, ``tables_t`` (durations, s): ``(outcome, steps)``, or ``(-1, step)`` at the first
    step whose length leaves [STEP_MIN, STEP_MAX] or whose duration leaves [T_MIN, T_MAX].
    The velocity is ``base`` throughout, or with ``redrawn`` ``base + amplitude (2 u[k] - 1)``
    for step ``k``; ``v_obs`` the first observation; ``world`` the switches or ``None`` (as in
    :func:`_fql_run`). ``explore``: ``None`` (greedy), or ``[P_greedy]`` for the epsilon-greedy
    choice at test time (docs/model.md §7.21): firing rule ``c`` at step ``k`` keeps its greedy
    step if the counter uniform ``(e (max_steps + 1) + k) 2 R + 2 c`` of ``key`` is below
    ``P_greedy``, else takes ``actions[floor(u A)]`` with the next one."""
    if world is None:  # the default world (as in :func:`_fql_run`)
        far = gap = triangles = False
    else:
        far = world[W_FAR_SIDE] != 0
        gap = world[W_GAP] != 0
        triangles = world[W_TRIANGLES] != 0
    x_rob, x_obs = 0.0, initial_distance
    k = 0
    while True:
        k += 1
        d_obs = _d_obs(x_rob, x_obs, size, far)
        if triangles:
            _fire_ends(d_obs, v_obs, fis, cv, cd, rules, alpha)
        else:
            _fire(d_obs, v_obs, fis, cv, cd, rules, alpha)
        if explore is None:
            y = alpha[0] * tables[r, rules[0]]
            for c in range(1, N_FIRE):
                y += alpha[c] * tables[r, rules[c]]  # eq. (3), greedy
        else:  # eq. (3) over epsilon-greedy local steps
            n_a = actions.size
            first = np.uint64((e * (max_steps + 1) + k) * 2 * N_FIRE)
            y = 0.0
            for c in range(N_FIRE):
                if _counter_uniform(key, first + np.uint64(2 * c)) < explore[0]:
                    a = tables[r, rules[c]]
                else:
                    a = actions[min(np.int64(_counter_uniform(key, first + np.uint64(2 * c + 1))
                                             * n_a), n_a - 1)]
                y = alpha[c] * a if c == 0 else y + alpha[c] * a
        if triangles:
            y = _maximum(y, STEP_MIN)
        if not (y >= STEP_MIN - 1e-12 and y <= STEP_MAX + 1e-12):
            return -1, k
        duration = DT
        if tables_t is not None:  # eq. (3) for the duration: 1 + sum_k alpha_k (T_k - 1)
            dt = alpha[0] * (tables_t[r, rules[0]] - DT)
            for c in range(1, N_FIRE):
                dt += alpha[c] * (tables_t[r, rules[c]] - DT)
            duration = DT + dt
            if not (duration >= T_MIN - 1e-12 and duration <= T_MAX + 1e-12):
                return -1, k
        drawn = base + amplitude * (2.0 * u[k] - 1.0) if redrawn else base
        v = v_obs if current else drawn
        d_before = _d_obs(x_rob, x_obs, size, far)
        x_rob, x_obs, _, out = _step(x_rob, x_obs, y, v, size, duration)
        v_obs = drawn
        if gap:
            v_obs = (d_before - _d_obs(x_rob, x_obs, size, far)) / duration
        if out != RUNNING or k >= max_steps:
            return out, k


@jit
def _greedy_run(tables, sizes, base_u, u, constant, v_const, v_base, amplitude, fis, cv, cd,
                initial_distance, max_steps, current, outcome, n_steps, world, tables_t, explore,
                actions, keys, episodes):
    """The loop of :func:`greedy_run`; ``world``: the switches, or ``None`` (as :func:`_fql_run`)."""
    rules = np.empty(N_FIRE, dtype=np.int64)
    alpha = np.empty(N_FIRE)
    start_zero = False if world is None else world[W_START_ZERO] != 0
    bad = -1
    for r in range(tables.shape[0]):
        base = v_const[r] if constant else v_base
        v_obs = base if constant else base + amplitude * (2.0 * base_u[r] - 1.0)
        out, k = _greedy_episode(tables, tables_t, r, sizes[r], base, 0.0 if start_zero else v_obs,
                                 amplitude, u[r], not constant, fis, cv, cd, initial_distance,
                                 max_steps, current, world, rules, alpha, explore, actions,
                                 keys[min(r, keys.size - 1)], episodes[min(r, episodes.size - 1)])
        if out < 0 and bad < 0:
            bad = r
        outcome[r] = max(out, RUNNING)
        n_steps[r] = k
    return bad


@jit
def greedy_run(tables, sizes, base_u, u, constant, v_const, v_base, amplitude, fis, cv, cd,
               initial_distance, max_steps, current, outcome, n_steps, world, tables_t, explore,
               actions, keys, episodes):
    """Greedy episodes, one per row of ``tables (n, rules)`` (step lengths, m) and of
    ``tables_t`` (durations, s), or ``None`` for 1-s steps.

    Velocity: ``constant`` -> ``v_const[row]`` m/s throughout; otherwise
    ``v_base + amplitude (2 u - 1)`` redrawn every step from ``u[row, k]`` (column 0: the
    second before the first step). ``world``: the rule switches of :func:`world_flags` (the
    loop :func:`_greedy_run`, compiled apart for the default world and for 1-s steps).
    ``explore``: ``None``, or ``[P_greedy]`` with the candidate ``actions`` (m), the counter
    keys ``keys`` (uint64, one per row) and the test-episode index of every row ``episodes``
    (:func:`_greedy_episode`). Writes the outcome codes and step counts; returns the first row
    whose step left [STEP_MIN, STEP_MAX] m or [T_MIN, T_MAX] s (then not simulated further),
    or -1.
    """
    if _any_set(world):
        return _greedy_run(tables, sizes, base_u, u, constant, v_const, v_base, amplitude, fis, cv,
                           cd, initial_distance, max_steps, current, outcome, n_steps, world,
                           tables_t, explore, actions, keys, episodes)
    return _greedy_run(tables, sizes, base_u, u, constant, v_const, v_base, amplitude, fis, cv, cd,
                       initial_distance, max_steps, current, outcome, n_steps, None, tables_t,
                       explore, actions, keys, episodes)


@jit
def _greedy_sweep(tables, sizes, velocities, fis, cv, cd, initial_distance, max_steps, outcome,
                  n_steps, world, tables_t, explore, actions, keys):
    """The loop of :func:`greedy_sweep`; ``world``: the switches, or ``None`` (as :func:`_fql_run`)."""
    rules = np.empty(N_FIRE, dtype=np.int64)
    alpha = np.empty(N_FIRE)
    start_zero = False if world is None else world[W_START_ZERO] != 0
    no_draws = np.zeros(1)
    m = velocities.size
    for r in range(tables.shape[0]):
        for j in range(m):
            v = velocities[j]  # the velocity of every step, observed before the first
            out, k = _greedy_episode(tables, tables_t, r, sizes[r], v, 0.0 if start_zero else v,
                                     0.0, no_draws, False, fis, cv, cd, initial_distance,
                                     max_steps, False, world, rules, alpha, explore, actions,
                                     keys[min(r, keys.size - 1)], j)
            if out < 0:
                return r * m + j
            outcome[r, j] = out
            n_steps[r, j] = k
    return -1


@jit
def greedy_sweep(tables, sizes, velocities, fis, cv, cd, initial_distance, max_steps, outcome,
                 n_steps, world, tables_t, explore, actions, keys):
    """:func:`greedy_run` of every table ``tables[i]`` (and ``tables_t[i]``; obstacle
    ``sizes[i]``) at every constant velocity ``velocities[j]`` (m/s), into ``outcome`` and
    ``n_steps`` ``(n, m)``, without repeating the tables per velocity; ``world`` and
    ``tables_t`` as there (the loop :func:`_greedy_sweep`, compiled apart for the default
    world and for 1-s steps); ``explore``, ``actions`` and ``keys`` (one per table) as there,
    the test-episode index of velocity ``j`` being ``j``. Returns the first bad row ``i * m +
    j``, or -1."""
    if _any_set(world):
        return _greedy_sweep(tables, sizes, velocities, fis, cv, cd, initial_distance,
                             max_steps, outcome, n_steps, world, tables_t, explore, actions, keys)
    return _greedy_sweep(tables, sizes, velocities, fis, cv, cd, initial_distance, max_steps,
                         outcome, n_steps, None, tables_t, explore, actions, keys)


__all__ = ["BLOCK_STEPS", "N_FIRE", "draws_per_step", "duration_arrays", "fis_arrays", "fql_run",
           "greedy_run", "greedy_sweep", "learn_on_test_compiled", "learner_arrays",
           "train_compiled", "world_flags"]
