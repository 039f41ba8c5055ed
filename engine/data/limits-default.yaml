# Machine (outer) limits of the default simulated machine (engine/data/machine-default.yaml).
# The software limits are the second layer behind the hardwired E-stop. Per-run (specimen)
# limits come with the run (engine.limits.RunLimits) and are checked as well, so they can only
# tighten these. SI units: N, N·m, m, rad. Six-wide lists: [Fx, Fy, Fz, Mx, My, Mz] for the
# wrench, [x, y, z, rx, ry, rz] for displacement, legs 1..6; null = no limit on that channel.
# Actions: indicate (event only) < hold (freeze the leg set-points) < stop (controlled unload)
# < disable (drives off). Every trip above indicate latches until the operator's reset.
#
# The thresholds are chosen to sit outside every shipped profile on its own specimen (the
# square-wave variants peak at 33 kN shear, 47 kN axial and 30.4 kN in a leg on the softened
# specimen), so a normal run never trips and its samples are those of a run without limits.
limits:
  wrench:                 # force and moment on the specimen (eq. 4)
    enabled: true
    abs: [40000.0, 40000.0, 120000.0, 4000.0, 4000.0, 4000.0]
    action: stop
  displacement:           # displacement and rotation of the platform from its unloaded pose
    enabled: true
    abs: [0.040, 0.040, 0.040, 0.25, 0.25, 0.25]
    action: stop
  leg_stroke:             # nut within home ± (stroke/2 − margin): ±55 mm of the ±60 mm stroke
    enabled: true
    margin_m: 0.005
    action: hold          # freeze short of the end stops
  leg_force:              # tared load cells: 90 % of the 50 kN range (drives: 30 kN continuous)
    enabled: true
    abs: [45000.0, 45000.0, 45000.0, 45000.0, 45000.0, 45000.0]
    action: stop
  following_error:        # |commanded − measured wrench|, lasting 0.1 s (a square step is not one)
    enabled: true
    abs: [15000.0, 15000.0, 30000.0, 300.0, 300.0, 300.0]
    persistence_ticks: 100
    action: hold
  specimen_protect:       # ARMED (specimen mounted, no test running): hold within a small window
    enabled: true
    abs: [1000.0, 1000.0, 1000.0, 20.0, 20.0, 20.0]
    action: hold
  break_detect:           # force collapses on a loaded DOF: displacement hold, never a runaway
    enabled: true
    min_command: [500.0, 500.0, 500.0, 5.0, 5.0, 5.0]
    gate: 0.3             # a DOF counts as loaded above 30 % of its peak command so far
    follow: 0.5           # ... and as following once the force reaches 50 % of the command
    collapse: 0.1         # a following DOF whose force falls below 10 % of the command ...
    persistence_ticks: 20 # ... for 20 ticks (the lag of a square step on a softened specimen: ≤ 10)
    action: hold
  watchdog:
    deadlines:            # missed control deadlines in a row (late by more than one period)
      enabled: true
      count: 50
      late_after_periods: 1.0
      action: stop
    stale:                # the reading's timestamp has not advanced
      enabled: true
      count: 10
      action: hold
    non_finite:           # always on: nothing is computed from a NaN or inf
      action: hold
