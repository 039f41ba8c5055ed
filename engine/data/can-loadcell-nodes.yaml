# A variant wiring: the six leg load cells are CANopen nodes of their own (CiA 404-style measuring
# amplifiers, 32-bit forces in 0.01 N), and the drives also send velocity actual. Each node sends
# its amplifier's two filtered values, as the drives' analog inputs do in can-default.yaml
# (engine.machine.CellAmplifier): the low-pass with the strut's τ = c_s/k_s (written to the
# nodes' lowpass_index at bring-up) and the sinc² (triangle) mean over two periods, so the
# estimator has what the simulator's oversampled cells give it. Six more frames per cycle:
# SYNC + 6 x 6-byte commands + 6 x 8-byte drive TPDOs + 6 x 8-byte load-cell TPDOs; 80 % of
# 1 Mbit/s then allows ~335 Hz (with one 32-bit force sample a node, 4-byte frames: ~372 Hz).
name: hexatest-can-loadcell-nodes
interface: socketcan
channel: can0
bitrate: 1000000
fd: false
max_bus_load: 0.8
control_rate_hz: null
heartbeat: {producer_ms: 100, consumer_timeout_ms: 300}
missing_pdo_cycles: 3
drives:
  node_ids: [1, 2, 3, 4, 5, 6]
  rpdo:
    - number: 1
      cob_id_base: 0x200
      entries:
        - {role: controlword, index: 0x6040, type: u16}
        - {role: target_position, index: 0x607A, type: i32, unit: 9.5367431640625e-09}
  tpdo:
    - number: 1
      cob_id_base: 0x180
      entries:
        - {role: statusword, index: 0x6041, type: u16}
        - {role: position_actual, index: 0x6064, type: i32, unit: 9.5367431640625e-09}
        - {role: velocity_actual, index: 0x2062, type: i16, unit: 1.0e-05}                 # m/s per count
load_cells:
  source: nodes
  node_ids: [11, 12, 13, 14, 15, 16]
  tpdo:
    - number: 1
      cob_id_base: 0x180
      entries:
        - {role: force_lowpass, index: 0x6130, subindex: 1, type: i32, unit: 0.01}         # N per count
        - {role: force_sinc2, index: 0x6130, subindex: 2, type: i32, unit: 0.01}           # N per count
  tare_index: 0x2100
