# Paper case 5.1: tension-bending-torsion composite loading of a constant-stiffness specimen.
#
# Units are SI throughout: N for Fz, N·m for Mx and Mz. Only Fz, Mx and Mz are loaded (Figure 6);
# Fx, Fy and My are commanded to zero, so the controller holds them at zero force.
#
# Amplitude choices (the paper gives the frequencies and the 2 s duration, not the load levels).
# Leg forces below are static, f = J^-T W at the home pose of engine/data/machine-default.yaml
# (inertia and gravity excluded):
# - Fz 20 kN: 0.21 N per leg per newton, so ~4.3 kN per leg, far inside the ±30 kN actuator
#   limit; with the paper's axial stiffness (2.0e5 N/mm) it is a ~0.1 mm extension, which the
#   encoders resolve well.
# - Mx and Mz 150 N·m: 5.3 and 3.3 N per leg per N·m, so a few hundred newtons on top of the
#   axial share; with the paper's torsional stiffness (2.0e7 N·mm/rad) ~7.5 mrad of rotation.
# - Mean 0 and phase 0 on all three channels: the paper loads them in step (Figure 7). The worst
#   leg then sees the three peaks together: 5.6 kN, still a factor of five below the limit.
name: tension-bending-torsion
title: Tension-bending-torsion (paper case 5.1)
description: >-
  Composite Fz, Mx and Mz loading of a specimen of constant stiffness, with rectangular or
  triangular waves, to check force following and stiffness estimation on an elastic specimen.
reference: "Wang, Fan & Chen (2014), section 5.1"
duration_s: 2.0
specimen: paper-steel   # constant stiffness (profiles/specimens/paper-steel.yaml)
default_variant: triangle
variants:
  square:
    description: >-
      3 Hz rectangular waves on Fz, Mx and Mz (Figure 7 a, b). Ideal steps, as in the paper;
      set rise_time_s on a segment to soften the edges.
    channels:
      Fz: {waveform: square, amplitude: 20000.0, frequency_hz: 3.0}
      Mx: {waveform: square, amplitude: 150.0, frequency_hz: 3.0}
      Mz: {waveform: square, amplitude: 150.0, frequency_hz: 3.0}
  triangle:
    description: 2.5 Hz triangular waves on Fz, Mx and Mz (Figure 7 c, d; Figures 8-10).
    channels:
      Fz: {waveform: triangle, amplitude: 20000.0, frequency_hz: 2.5}
      Mx: {waveform: triangle, amplitude: 150.0, frequency_hz: 2.5}
      Mz: {waveform: triangle, amplitude: 150.0, frequency_hz: 2.5}
