"""Compiled kernels of the controller's set-point shaping: a command jump becomes a coordinated,
acceleration-limited move of the six nuts (:func:`shape_command`, :func:`clamp_to_step`), and
the set-point sent never moves faster than the drives (:func:`rate_limit`); called by
:func:`engine.kernels_control.control_step`. Conventions as in :mod:`engine.kernels`."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .kernels_layout import (
    CMD_SHAPED,
    CMD_TARGET,
    DT,
    HAS_TARGET,
    MOVING,
    Q_SHAPED,
    Q_TARGET,
    SHAPE_ACCEL,
    SHAPE_MOVE,
    SHAPE_RATIO,
    STEP_LAST,
    V_MAX,
)

Array = NDArray[np.float64]


@njit(cache=True)
def shape_command(cmd: Array, q_ff: Array, st: Array, par: Array) -> bool:
    """Set-point shaping: slow a command jump down to a move all six drives can follow.

    ``q_ff`` is the feed-forward of ``cmd``; ``st[Q_SHAPED]`` that of the last shaped command
    ``st[CMD_SHAPED]``. If some nut would have to move faster than SHAPE_RATIO × V_MAX to get
    there in one tick (a square-wave edge), ``cmd`` is moved back onto the straight line from
    the last shaped command, to the fraction of the way that keeps the fastest nut at the cap
    (the feed-forward is close to linear in the command over one tick). All nuts then move in
    proportion and the platform along a straight line in wrench space; unshaped, each drive
    slews at its own velocity limit, the legs arrive one after another, and on a soft specimen
    the path's detour loads the stiff shear axes several times their amplitude.

    With SHAPE_ACCEL > 0 the move also has an acceleration limit: the fastest nut's step grows
    by a·Δt² a tick from its last step and shrinks to √(2 a·Δt²·d) + (the target's own move this
    tick) with d the distance left, so the move starts and ends without a velocity jump (a
    trapezoidal profile). Without it the shaped edge starts and stops at full speed in one tick,
    and the platform's inertia then spikes the measured wrench (eq. 4, the M̂θ̈ estimate is
    half a tick late): on the 5× softer specimen the square's Mz overshot 6.5 %. The limit only
    acts on a move that needs shaping (a jump, until it has arrived): a continuous command
    (sine, triangle, the unload ramp) is left as it is.
    Returns whether it shaped.
    """
    cap = par[SHAPE_RATIO] * par[V_MAX] * par[DT]
    worst = 0.0
    for i in range(6):
        d = abs(q_ff[i] - st[Q_SHAPED, i])
        if d > worst:  # noqa: PLR1730 - a NaN distance is skipped, not divided by
            worst = d
    accel = par[SHAPE_ACCEL]
    if accel > 0.0:
        step = shaped_step(cmd, q_ff, worst, cap, accel * par[DT] * par[DT], st)
        if step > 0.0:
            cap = step
    if not worst > cap:
        st[SHAPE_MOVE, STEP_LAST] = worst if not math.isnan(worst) else 0.0
        st[SHAPE_MOVE, MOVING] = 0.0
        return False
    st[SHAPE_MOVE, STEP_LAST] = cap
    st[SHAPE_MOVE, MOVING] = 1.0
    s = cap / worst
    for i in range(6):
        cmd[i] = st[CMD_SHAPED, i] + s * (cmd[i] - st[CMD_SHAPED, i])
    return True


@njit(cache=True)
def shaped_step(  # noqa: PLR0917 - numba kernels take positional arguments
    cmd: Array, q_ff: Array, worst: float, cap: float, du: float, st: Array
) -> float:
    """The fastest nut's step this tick on an acceleration-limited shaped move (0: no limit
    applies, the move is not shaped). ``du`` is the step's change per tick, a·Δt²."""
    moved = 0.0  # the target's own move this tick: zero on a plateau, large on a jump's tick
    same = True
    for i in range(6):
        if cmd[i] != st[CMD_TARGET, i]:
            same = False
    if st[SHAPE_MOVE, HAS_TARGET] > 0.0 and not same:
        for i in range(6):
            d = abs(q_ff[i] - st[Q_TARGET, i])
            if d > moved:  # noqa: PLR1730 - a NaN distance is skipped
                moved = d
    for i in range(6):
        st[Q_TARGET, i] = q_ff[i]
        st[CMD_TARGET, i] = cmd[i]
    st[SHAPE_MOVE, HAS_TARGET] = 1.0
    if not (worst > cap or st[SHAPE_MOVE, MOVING] > 0.0):
        return 0.0
    step = st[SHAPE_MOVE, STEP_LAST] + du
    brake = moved + (math.sqrt(2.0 * du * worst) if worst > 0.0 else 0.0)
    if brake < step:  # noqa: PLR1730
        step = brake
    if step > cap:  # noqa: PLR1730
        step = cap
    if step < du:  # noqa: PLR1730 - a move always progresses
        step = du
    return step


@njit(cache=True)
def clamp_to_step(q_ff: Array, st: Array) -> None:
    """Hold a shaped tick's feed-forward to the move's step: ``q_ff`` is moved back onto the
    straight line from the last shaped one (``st[Q_SHAPED]``) so that its fastest nut moves
    ``st[SHAPE_MOVE, STEP_LAST]``. A command jump is already there (to first order); what is
    not is the move of the compliance K̂_e⁻¹ under a constant command, which the shaping's
    wrench-space interpolation cannot slow."""
    rate_limit(q_ff, st[Q_SHAPED], st[SHAPE_MOVE, STEP_LAST])


@njit(cache=True)
def rate_limit(q: Array, prev: Array, cap: float) -> bool:
    """Scale the set-point's move from ``prev`` so that its fastest nut moves at most ``cap``
    (all in proportion: the platform keeps its direction). Returns whether it limited.

    What the feed-forward and the feedback ask together can exceed what the drives deliver:
    at the end of case 5.2's softening the torsion's compliance rises 9 % a tick, and holding
    Mz would turn the platform at ~4 rad/s. Each drive then slews at its own velocity limit,
    the legs fall behind by different amounts, and the platform's detour loads the soft shear
    axes: with an exact, lag-free compliance (a diagnostic) true Fy reached 82 % over its
    target, 5.5 % with this limit at the drives' velocity. The integral pauses meanwhile."""
    if not cap > 0.0:
        return False
    worst = 0.0
    for i in range(6):
        d = abs(q[i] - prev[i])
        if d > worst:  # noqa: PLR1730 - a NaN distance is skipped
            worst = d
    if not worst > cap:
        return False
    s = cap / worst
    for i in range(6):
        q[i] = prev[i] + s * (q[i] - prev[i])
    return True
