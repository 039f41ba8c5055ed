# High-cycle fatigue under force control (ASTM E466 / ISO 1099): constant-amplitude sine at
# stress ratio R = σmin/σmax = 0.1, 10-20 Hz, run until failure or runout (10^7 cycles).
#
# Units are SI: N for Fz. Only Fz is cycled; the other five components are commanded to zero.
#
# Specimen and load levels. The specimen is the smooth AISI 4340 bar of
# profiles/specimens/smooth-steel-4340.yaml (d = 8 mm, stress area A = k·L/E = 50.27 mm²).
# With R = 0.1 the mean is σm = σa·(1 + R)/(1 − R) = 11/9·σa. Lives below are the preset's
# stress-life prediction with its own mean-stress correction (manson-halford, i.e. Morrow:
# σar = σa/(1 − σm/σ'f), then Basquin σar = σ'f (2N)^b), engine.fatigue.LifeModel.basquin_cycles:
# - sine: σa = 560 MPa (Fz 28.15 kN ± about a 34.41 kN mean, peak 62.56 kN): N_f ≈ 3.4e3
#   cycles (a short life, chosen so that a virtual test to failure takes ~3 simulated minutes).
# - below-endurance: σa = 380 MPa (19.10 ± 23.34 kN): σar = 513 MPa, under the preset's 540 MPa
#   endurance limit, so no cycle does damage and the test runs out.
# Leg forces (0.21 N per leg per newton of Fz at the home pose) stay under 14 kN, well inside the
# ±30 kN limit. At these levels the first loading to the peak is plastic on the preset's cyclic
# curve (σmax above its 0.2 % cyclic yield of ~860 MPa); the stable loops are nearly elastic.
#
# Controller. The profile names the fixed-gain PID (`controller:` below; a run that names its
# own controller, e.g. `--controller adaptive`, replaces it): the adaptive controller with its
# default adaptation (the RLS) scales its gain by the estimated compliance, which is ~20× the
# elastic one during that plastic first loading, and chatters at every reversal (measured on the
# default machine). The PID's nominal stiffness (2.0e8 N/m) is the bar's elastic one. The
# adaptive controller with `--adaptation unloading` follows the bar's unloading (elastic)
# stiffness instead and holds it as the PID does (README, "Fatigue"): the sine variant ends at
# cycle 3,056 with it, 3,095 with the PID, peaks and valleys on target in both.
#
# Peak/valley compensation. At 20 Hz the plain loop overshoots: with the PID on this specimen
# the valleys by −3 … −4 % of range after the first 20 cycles and the amplitude by ~7 %, which
# is ~2× the damage rate (the adaptive loop on the elastic paper specimen: ±5.8 % of range).
# `compensation: peak_valley` corrects the command amplitude and mean cycle by cycle so that the
# measured peaks and valleys reach their targets (within 1 % of range from cycle ~8, 0.06 % from
# cycle 21: tests/engine/test_fatigue_hcf.py). The `uncompensated` variant switches it off.
#
# End of test (force control): the stable cycle is the first 20 consecutive cycles whose secant
# stiffness and displacement amplitude stay within 1 %; the test fails at a 10 % stiffness drop or
# a 10 % displacement-amplitude growth from it, or runs out at 10^7 cycles. duration_s leaves room
# for the runout at 10 Hz (1 s ramp + 10^7 cycles / 10 Hz); the end-of-test monitor, not the
# program clock, ends the test.
name: hcf
title: High-cycle fatigue, force control, R = 0.1 (ASTM E466)
description: >-
  Constant-amplitude sine on Fz at stress ratio 0.1, 20 Hz (10 Hz variant), peak/valley
  compensated, to failure (10 % stiffness drop or displacement growth from the stable cycle)
  or runout at 10^7 cycles.
reference: "ASTM E466 / ISO 1099; Dowling (2013) ch. 9-10 for the life prediction"
duration_s: 1000001.0
specimen: smooth-steel-4340
controller: {kind: pid}
default_variant: sine
fatigue:
  channel: Fz
  control: force
  stiffness_drop: 0.10
  displacement_growth: 0.10
  load_drop: null          # a strain-control criterion; not used under force control
  stable_window: 20
  stable_tolerance: 0.01
  runout_cycles: 10000000
  # Storage: the full samples of cycles 1, 2, 5, 10, 20, 50, … (and the last 3 before the end);
  # a summary row of every cycle (see README, "Fatigue runs": 63 kB of waveforms per decade).
  log: {waveforms: "1-2-5", final_cycles: 3}
variants:
  sine:
    description: 20 Hz, σa = 560 MPa (N_f ≈ 3.4e3 by Basquin), peak/valley compensated.
    channels:
      Fz:
        - {waveform: ramp, to: 34405.6, duration_s: 1.0}
        - {waveform: sine, amplitude: 28150.0, mean: 34405.6, frequency_hz: 20.0,
           compensation: peak_valley}
  sine-10hz:
    description: The same level at 10 Hz.
    channels:
      Fz:
        - {waveform: ramp, to: 34405.6, duration_s: 1.0}
        - {waveform: sine, amplitude: 28150.0, mean: 34405.6, frequency_hz: 10.0,
           compensation: peak_valley}
  uncompensated:
    description: 20 Hz, σa = 560 MPa, without peak/valley compensation (the plain loop).
    channels:
      Fz:
        - {waveform: ramp, to: 34405.6, duration_s: 1.0}
        - {waveform: sine, amplitude: 28150.0, mean: 34405.6, frequency_hz: 20.0}
  below-endurance:
    description: 20 Hz, σa = 380 MPa, below the endurance limit after the mean-stress correction.
    channels:
      Fz:
        - {waveform: ramp, to: 23344.4, duration_s: 1.0}
        - {waveform: sine, amplitude: 19100.0, mean: 23344.4, frequency_hz: 20.0,
           compensation: peak_valley}
