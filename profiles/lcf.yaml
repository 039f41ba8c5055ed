# Low-cycle fatigue under strain control (ASTM E606 / ISO 12106): fully reversed (strain ratio
# R_ε = ε_min/ε_max = −1) triangle waveform, sharp reversals, constant strain rate, run until
# failure by a load drop from the stable cycle, or runout.
#
# Control modes (engine/modes.py): `control: {Fz: strain}` makes the Fz channel the axial strain
# ε = δz/L over the specimen's gauge length (geometry.gauge_length_m, 50 mm on the preset), a
# dimensionless command (m/m); the controller holds the platform at z = ε·L from its unloaded
# pose (exact IK of the pose plus the legs' measured compression, with an integral correction on
# the measured deformation). The other five DOFs stay in force control at zero load, so the
# specimen is not side-loaded. The recorded cmd_Fz column holds the strain; meas_Fz the force.
#
# Specimen and level. The smooth AISI 4340 bar of profiles/specimens/smooth-steel-4340.yaml.
# Coffin–Manson–Basquin of the preset (engine.fatigue.LifeModel.coffin_manson_cycles):
# - triangle (default): ε_a = 2 % at 1 Hz (strain rate 0.08 /s, a virtual-test speed; a lab
#   runs 1e-3 … 1e-2 /s): N_f ≈ 192 cycles; stable stress amplitude on the cyclic curve
#   ≈ 1127 MPa (Fz ≈ ±56.7 kN, leg forces ≈ ±12 kN, nut motion ≈ ±1 mm).
# - triangle-0p8pct: ε_a = 0.8 % at 0.5 Hz (strain rate 0.016 /s): N_f ≈ 1.8e3 cycles.
#
# End of test (strain control): the stable cycle is the first 20 consecutive cycles whose load
# amplitude stays within 1 %; the test fails at a 10 % drop of the load amplitude from it, or
# runs out at 10^6 cycles (LCF lives are short; a lab's runout for strain control is typically
# 10^6 or less). duration_s leaves room for the runout at the slowest variant.
name: lcf
title: Low-cycle fatigue, strain control, R = −1 (ASTM E606)
description: >-
  Fully reversed triangle strain on the axis (z), 2 % amplitude at 1 Hz, the other DOFs at
  zero force, to failure (10 % load drop from the stable cycle) or runout at 10^6 cycles.
reference: "ASTM E606 / ISO 12106; Dowling (2013) ch. 14 for the strain-life prediction"
duration_s: 2000001.0
specimen: smooth-steel-4340
default_variant: triangle
fatigue:
  channel: Fz
  control: strain
  load_drop: 0.10
  stiffness_drop: null       # force-control criteria; not used under strain control
  displacement_growth: null
  stable_window: 20
  stable_tolerance: 0.01
  runout_cycles: 1000000
variants:
  triangle:
    description: ε_a = 2 % at 1 Hz (N_f ≈ 192 by Coffin–Manson).
    control: {Fz: strain}
    channels:
      Fz: {waveform: triangle, amplitude: 0.02, frequency_hz: 1.0}
  triangle-0p8pct:
    description: ε_a = 0.8 % at 0.5 Hz (N_f ≈ 1.8e3 by Coffin–Manson).
    control: {Fz: strain}
    channels:
      Fz: {waveform: triangle, amplitude: 0.008, frequency_hz: 0.5}
