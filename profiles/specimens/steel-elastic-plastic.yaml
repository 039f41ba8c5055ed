# The paper-steel elastic stiffness (see paper-steel.yaml for the reading of the paper's values)
# with per-DOF bilinear kinematic hardening and fracture. ASSUMPTIONS throughout; the paper has
# no plasticity model (it only says the stiffness "changes largely after the yield point", §1).
# Axial values match a bar of d = 8 mm over a 50 mm gauge length: EA/L = 2.01e8 N/m and
# 25 kN / A = 497 MPa yield (a quenched-and-tempered carbon steel). The rotational stiffness and
# yield moments are nominal, not derived from that bar (an 8 mm bar would yield at ~25 N·m).
name: steel-elastic-plastic
description: Paper-steel stiffness, yield on z at 25 kN and rotations at 250 N·m, 5 % hardening
material: steel, bilinear kinematic hardening (nominal)
geometry:
  gauge_length_m: 0.050
  diameter_m: 0.008
#          kx     ky     kz     krx    kry    krz
stiffness: [2.0e8, 2.0e8, 2.0e8, 2.0e4, 2.0e4, 2.0e4]   # N/m ×3, N·m/rad ×3
damping_s: 2.0e-5   # assumption, as paper-steel.yaml (on the elastic stiffness)
plastic:
  # Yield force / moment per DOF; null = stays elastic (shear x, y is not modelled to yield).
  # z yields at δ = 25e3 / 2e8 = 0.125 mm; rotations at 250 / 2e4 = 12.5 mrad.
  yield: [null, null, 25.0e3, 250.0, 250.0, 250.0]   # N, N·m
  hardening_ratio: 0.05   # post-yield tangent = 5 % of the elastic stiffness
fracture:
  # Accumulated plastic deformation Σ|Δδp| per DOF (m, rad) — summed over every cycle, so a
  # low-cycle-fatigue test also ends in fracture. z: 5 mm = 10 % of the 50 mm gauge length.
  # Consequences: a ±0.25 mm axial cycle accumulates 4(1 − 0.05)(0.25 − 0.125) = 0.475 mm per
  # cycle and breaks in its 11th cycle (≈ 2.1 s at 5 Hz); a monotonic pull reaches ≈ 77 kN first,
  # because bilinear hardening never saturates (real steel would neck well before that).
  plastic_strain_limit: [null, null, 5.0e-3, 0.2, 0.2, 0.2]
  residual_factor: 1.0e-4   # a crack through the section leaves 0.01 % of the stiffness
  duration_s: 0.002         # the stiffness falls linearly over 2 ms
