# Paper case 5.2: six-component loading of a specimen whose stiffness falls to 10 % of its
# original value between 0.7 s and 0.8 s (crack growth or yield), testing the adaptive controller.
#
# Units are SI throughout: N for Fx, Fy, Fz and N·m for Mx, My, Mz. All six channels run at
# 2.5 Hz for 2 s (section 5.2, Figures 12-19); the load levels are our choice (the
# paper's text does not state them).
#
# Amplitude choices. Leg forces below are static, f = J^-T W at the home pose of
# engine/data/machine-default.yaml (inertia and gravity excluded):
# - Fz 20 kN axial, as in case 5.1 (0.21 N per leg per newton). Fx and Fy 5 kN shear: the legs
#   are far less efficient sideways (0.8 N per leg per newton), so 5 kN costs about as much leg
#   force as the 20 kN axial load.
# - Mx, My, Mz 100 N·m (5.3, 5.0, 3.3 N per leg per N·m), a little below case 5.1's 150 N·m
#   because six channels now add up.
# - Mean 0 everywhere.
# - Phases 0, 60, 120, 180, 240, 300 degrees in DOF order: the channels peak at different times,
#   so the wrench direction sweeps through the space and the loading is truly six-component
#   rather than one fixed direction scaled by a common waveform. The softening at 0.7-0.8 s then
#   catches every channel at a different point of its cycle.
# - Worst leg force over the 2 s: 7.3 kN (sine), 6.2 kN (triangle), 10.2 kN (rectangular, where
#   all six channels sit at full amplitude at once), all well inside the ±30 kN limit.
name: six-component
title: Six-component loading, softening specimen (paper case 5.2)
description: >-
  All six wrench components at 2.5 Hz with staggered phases on a specimen that softens to 10 %
  of its stiffness between 0.7 s and 0.8 s; sine, triangle and rectangular variants.
reference: "Wang, Fan & Chen (2014), section 5.2"
duration_s: 2.0
specimen: paper-softening   # stiffness to 10 % between 0.7 and 0.8 s (profiles/specimens/)
default_variant: sine
variants:
  sine:
    description: 2.5 Hz sinusoids on all six channels (Figures 12, 14a, 15, 16).
    channels:
      Fx: {waveform: sine, amplitude: 5000.0, frequency_hz: 2.5, phase_deg: 0.0}
      Fy: {waveform: sine, amplitude: 5000.0, frequency_hz: 2.5, phase_deg: 60.0}
      Fz: {waveform: sine, amplitude: 20000.0, frequency_hz: 2.5, phase_deg: 120.0}
      Mx: {waveform: sine, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 180.0}
      My: {waveform: sine, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 240.0}
      Mz: {waveform: sine, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 300.0}
  triangle:
    description: 2.5 Hz triangular waves on all six channels (Figures 13, 14b).
    channels:
      Fx: {waveform: triangle, amplitude: 5000.0, frequency_hz: 2.5, phase_deg: 0.0}
      Fy: {waveform: triangle, amplitude: 5000.0, frequency_hz: 2.5, phase_deg: 60.0}
      Fz: {waveform: triangle, amplitude: 20000.0, frequency_hz: 2.5, phase_deg: 120.0}
      Mx: {waveform: triangle, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 180.0}
      My: {waveform: triangle, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 240.0}
      Mz: {waveform: triangle, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 300.0}
  rectangular:
    description: >-
      2.5 Hz rectangular waves on all six channels (Figure 17: step response before and after
      the softening). Ideal steps, as in the paper.
    channels:
      Fx: {waveform: square, amplitude: 5000.0, frequency_hz: 2.5, phase_deg: 0.0}
      Fy: {waveform: square, amplitude: 5000.0, frequency_hz: 2.5, phase_deg: 60.0}
      Fz: {waveform: square, amplitude: 20000.0, frequency_hz: 2.5, phase_deg: 120.0}
      Mx: {waveform: square, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 180.0}
      My: {waveform: square, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 240.0}
      Mz: {waveform: square, amplitude: 100.0, frequency_hz: 2.5, phase_deg: 300.0}
