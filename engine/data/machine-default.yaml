# The default simulated machine. Geometry (joint circles, layout angles) is Table 1 of
# Wang, Fan & Chen (2014). EVERYTHING ELSE IS AN ASSUMPTION chosen to be realistic for a
# ~30 kN electromechanical hexapod test frame; replace it with measured values for a real machine.
name: hexatest-sim-1
description: Simulated 6-DOF Stewart-platform test machine (paper Table 1 geometry)
geometry:
  platform_radius_m: 0.125        # Table 1: spherical joints A_i on a 125 mm circle
  base_radius_m: 0.425            # Table 1: Hooke joints B_i on a 425 mm circle
  platform_layout_angle_deg: 22.0 # Table 1
  base_layout_angle_deg: 40.0     # Table 1
  home_height_m: 0.40             # assumption: joint plane to joint plane at home
  spherical_cone_max_deg: 30.0    # assumption: catalogue value of a preloaded ball joint
  hooke_cone_max_deg: 40.0        # assumption
inertia:
  platform_mass_kg: 45.0          # assumption: steel platform + upper grip
  platform_com_m: [0.0, 0.0, 0.03]
  platform_inertia_kg_m2: [0.45, 0.45, 0.80]
  leg_upper_mass_kg: 3.0          # assumption: piston tube + load cell, moves with the platform joint
  leg_upper_com_from_platform_joint_m: 0.12
  leg_lower_mass_kg: 9.0          # assumption: motor + housing, swings about the Hooke joint
  leg_lower_com_from_base_joint_m: 0.15
actuator:
  screw_lead_m: 0.010             # assumption: 10 mm lead ball screw
  motor_inertia_kg_m2: 5.0e-4     # assumption: reflected mass J(2π/lead)² ≈ 197 kg per leg
  force_limit_n: 30000.0          # assumption: continuous axial force of the screw/motor
  velocity_limit_m_s: 0.25        # assumption: 1500 rpm × 10 mm
  stroke_m: 0.120                 # assumption: ±60 mm about the home length
  servo_bandwidth_hz: 60.0        # assumption: closed position loop of the drive
  servo_damping: 0.8
  viscous_friction_n_s_m: 2000.0
  # hold: each cyclic set-point is held for the period (zero-order hold). linear: the drive
  # interpolates between set-points (CiA 402 CSP), as a real CSP drive does; the controller's
  # inertia feed-forward predicts the drives either way.
  setpoint_interpolation: linear
stiffness:
  leg_stiffness_n_m: 3.0e8        # assumption: screw, nut, bearings and tube
  load_cell_stiffness_n_m: 2.0e9  # assumption: 50 kN strain-gauge cell
  leg_damping_n_s_m: 2.0e4
sensors:
  load_cell_range_n: 50000.0
  load_cell_noise_n: 3.0          # assumption: 1 sigma, ~0.006 % of range
  load_cell_offset_max_n: 20.0    # zero offset before tare
  load_cell_bits: 20
  encoder_counts_per_rev: 1048576 # 20-bit absolute encoder: 9.5 nm per count at 10 mm lead
rates:
  control_rate_hz: 1000.0
  # Plant integration steps per control tick (a simulator setting, not a machine property). 8
  # (125 µs) resolves the legs' 300-700 Hz modes: halving the step changes the six-component
  # case's p95 following error by <= 0.15 % of amplitude (docs/step-halving.md). 1 (the default
  # before session 15) damps them numerically and does not converge; it runs ~1.3x faster.
  plant_substeps: 8
assumptions:
  - Only Table 1 geometry comes from the paper; masses, actuator, stiffness and sensor data are assumed.
  - The drive rejects load force below its force limit (velocity/current loops much faster than the force loop).
  - Leg masses are lumped (upper part at the platform joint, lower part swinging about the base joint).
