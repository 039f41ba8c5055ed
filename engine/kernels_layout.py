"""The layout of the compiled controller's arrays (:mod:`engine.kernels_control`): the rows of
its state ``st``, the entries of its constants ``par`` and integer ``flags``, the rows of its
output and the bits of its status. Shared by the controller's kernels and
:class:`engine.control.ForceController`, which builds the arrays.
"""

from __future__ import annotations

# Rows of the controller's state array ``st`` (all 6-vectors).
(
    REF_X,
    REF_XD,
    PEAK,
    CMD_PREV,
    INTEGRAL,
    DMEAS,
    F_PREV,
    SMOOTH_PREV,
    Q0,
    FF_OFFSET,
    INERTIA,
    W_PREV,
    CMD_SHAPED,
    Q_SHAPED,
    SHAPE_MOVE,
    Q_TARGET,
    CMD_TARGET,
    Q_OUT_PREV,
    CMD_RAW_PREV,
) = range(19)
C_PREV = 19  # rows C_PREV … C_PREV + 5: the compliance K̂_e⁻¹ of the last tick (6×6)
N_STATE_ROWS = 25
# Entries of the row SHAPE_MOVE: the fastest nut's step last tick (m), whether Q_TARGET and
# CMD_TARGET hold last tick's target yet, whether a shaped move is under way. Q_OUT_PREV is the
# last set-point sent (the rate limit's origin). CMD_RAW_PREV is the last tick's command as the
# program gave it (before shaping): a held command is one equal to it.
STEP_LAST, HAS_TARGET, MOVING = 0, 1, 2
# Entries of the constants ``par``.
DT, C_LEGS, V_MAX, A_D, KP, KI, KD, BW_RATIO = range(8)
PHI = 8  # Φ00, Φ01, Φ10, Φ11 of the drive model (reference model), then Γ00 … Γ11
GAMMA = 12
SHAPE_RATIO = 16  # set-point shaping: the feed-forward nut speed cap, a fraction of V_MAX
KX = 17  # integral gain of the displacement DOFs' correction on the measured deformation, 1/s
SHAPE_ACCEL = 18  # set-point shaping: the fastest nut's acceleration on a shaped move, m/s²
RATE_RATIO = 19  # the set-point's coherent rate limit, a fraction of V_MAX (0 = off)
GAMMA1 = 20  # Γ₁00 … Γ₁11: the drive model's response to a set-point ramping over the tick
N_PAR = 24
# Entries of the integer ``flags`` (HAS_PREV and PRIMED are state, set by the kernel).
(
    HAS_PREV,
    PRIMED,
    REFERENCE_MODEL,
    VELOCITY_FF,
    FEEDFORWARD,
    BANDWIDTH,
    REF_NUTS,
    SHAPING,
    INERTIA_FF,
    LINEAR_SETPOINT,
    RETUNE_TRANSFER,
) = range(11)
N_FLAGS = 11
# Rows of the output ``out``.
OUT_Q, OUT_QD, OUT_FD, OUT_E, OUT_KP = range(5)
N_OUT = 5
# Bits of the returned status.
SLEWING, STEP, SINGULAR, SHAPED, RATE_LIMITED = 1, 2, 4, 8, 16
