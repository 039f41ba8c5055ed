# High-cycle fatigue under force control with block loading and a load spectrum: the hcf
# profile's specimen, stress ratio and control (profiles/hcf.yaml), with the load level changing
# block by block, the block sequence repeated until failure or runout.
#
# Units are SI: N for Fz. Only Fz is cycled; the other five components are commanded to zero.
#
# Blocks (engine/blockspec.py, engine/fatigue/blocks.py). `waveform: blocks` is a sequence of
# constant-amplitude blocks, each a whole number of sine cycles from the mean going up; a block
# changes level at a cycle boundary, and its first quarter period rises from where the previous
# block ended to its own peak, so the command never steps. The sequence is one *pass*;
# `repeat: null` repeats it until the end-of-test monitor ends the test (a count: that many
# passes, then the program ends). `waveform: spectrum` is a table of levels with their cycles
# per pass, as fractions of `scale`, ordered low-high-low (the Gassner block-program order:
# symmetric, so no pass starts or ends on its largest level; see engine/fatigue/blocks.py).
#
# Levels (stress ratio R = 0.1 throughout, σm = 11/9·σa; stress area A = 50.27 mm² of the
# smooth AISI 4340 bar). Lives are the preset's own (strain-life, manson-halford, compatible
# cyclic curve, which is Morrow–Basquin under force control), engine.fatigue.LifeModel:
# - σa = 560 MPa: Fz 28150.0 ± 34405.6 N, N_f = 3.38e3 cycles (the hcf profile's level)
# - σa = 500 MPa: Fz 25132.9 ± 30717.9 N, N_f = 2.53e4 cycles
#
# Miner prediction (engine.fatigue.blocks.predict_block_life: one pass rainflow-counted as a
# repeating history, ASTM E1049, then D = Σ n/N_f):
# - two-level: 1000 cycles at 500 MPa + 100 at 560 MPa per pass: D = 0.0691 per pass
#   (0.0395 + 0.0296, and 0.00002 for the one cycle per pass from the high peak to the low
#   valley, which rainflow counts and Σ n_i/N_i does not), 14.5 passes = 1.59e4 cycles to
#   failure (~13 simulated minutes at 20 Hz).
# - spectrum: 7 levels from 0.6 to 1.0 of the 560 MPa level's peak (62555.6 N), 2900 cycles a
#   pass: D = 0.00899 per pass, 111 passes = 3.2e5 cycles to failure. The 0.6 and 0.7 levels are
#   below the endurance limit on their own (σar < 540 MPa) and do no damage; the cycles that
#   rainflow closes across levels do a little (0.9 % of D).
# The specimen's own damage follows the same rule cycle by cycle; measured on a short run of both
# variants: tests/engine/fatigue/test_blocks_run.py.
#
# Peak/valley compensation (`compensation: peak_valley`) keeps a correction per level: a block
# that returns to a level resumes that level's correction; a level met for the first time starts
# from the last one learned (the loop's amplitude error is a property of the loop at 20 Hz, near
# the same at both levels). The first cycle of each block is measured but not used.
#
# End of test (force control), per level: the stable cycle and the 10 % stiffness drop or
# displacement-amplitude growth are found within each level (a block change is not a failure);
# the first 2 cycles after a level change are counted but not compared. Runout at 10^7 cycles.
# The profile names the fixed-gain PID (`controller:` below), as hcf.yaml explains.
name: hcf-blocks
title: High-cycle fatigue, block loading and load spectrum, force control, R = 0.1
description: >-
  Fz sine at 20 Hz, R = 0.1, on the AISI 4340 bar: two-level blocks (1000 cycles at 500 MPa,
  100 at 560 MPa) or a 7-level low-high-low spectrum, repeated until failure (per-level 10 %
  stiffness drop or displacement growth) or runout at 10^7 cycles; peak/valley compensated
  per level.
reference: "ASTM E466 / ISO 1099; ASTM E1049 (rainflow); Gassner block-program test; Dowling (2013) ch. 9-10, 14"
duration_s: 1000001.0
specimen: smooth-steel-4340
controller: {kind: pid}
default_variant: two-level
fatigue:
  channel: Fz
  control: force
  stiffness_drop: 0.10
  displacement_growth: 0.10
  load_drop: null          # a strain-control criterion; not used under force control
  stable_window: 20
  stable_tolerance: 0.01
  runout_cycles: 10000000
  log: {waveforms: "1-2-5", final_cycles: 3}
variants:
  two-level:
    description: 1000 cycles at σa = 500 MPa, 100 at 560 MPa, repeated (Miner 14.5 passes).
    channels:
      Fz:
        - {waveform: ramp, to: 30717.9, duration_s: 1.0}
        - waveform: blocks
          frequency_hz: 20.0
          compensation: peak_valley
          repeat: null       # until failure or runout
          blocks:
            - {amplitude: 25132.9, mean: 30717.9, cycles: 1000}   # σa 500 MPa, N_f 2.53e4
            - {amplitude: 28150.0, mean: 34405.6, cycles: 100}    # σa 560 MPa, N_f 3.38e3
  spectrum:
    description: 7-level spectrum at R = 0.1, low-high-low, 2900 cycles a pass (Miner 111 passes).
    channels:
      Fz:
        - {waveform: ramp, to: 20643.3, duration_s: 1.0}   # the first block's mean (0.6 level)
        - waveform: spectrum
          frequency_hz: 20.0
          compensation: peak_valley
          scale: 62555.6     # N: the peak of the 560 MPa level; the rows are fractions of it
          order: low-high-low
          repeat: null
          levels:            # σa; N_f alone
            - {max: 1.00, min: 0.100, cycles: 4}      # 560 MPa; 3.38e3
            - {max: 0.95, min: 0.095, cycles: 16}     # 532 MPa; 8.54e3
            - {max: 0.90, min: 0.090, cycles: 40}     # 504 MPa; 2.21e4
            - {max: 0.85, min: 0.085, cycles: 120}    # 476 MPa; 5.86e4
            - {max: 0.80, min: 0.080, cycles: 320}    # 448 MPa; 1.61e5
            - {max: 0.70, min: 0.070, cycles: 800}    # 392 MPa; below the endurance limit
            - {max: 0.60, min: 0.060, cycles: 1600}   # 336 MPa; below the endurance limit
