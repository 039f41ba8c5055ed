# A mapping that carries everything the simulator passes in-process (velocity feed-forward, 32-bit
# force) on CAN FD, so the CAN path and SimMachine can be compared reading for reading.
name: exact
fd: true
drives:
  rpdo:
    - number: 1
      cob_id_base: 0x200
      entries:
        - {role: controlword, index: 0x6040, type: u16}
        - {role: target_position, index: 0x607A, type: i32, unit: 9.5367431640625e-09}
    - number: 2
      cob_id_base: 0x300
      entries:
        - {role: velocity_offset, index: 0x60B1, type: i32, unit: 1.0e-9}
  tpdo:
    - number: 1
      cob_id_base: 0x180
      entries:
        - {role: statusword, index: 0x6041, type: u16}
        - {role: position_actual, index: 0x6064, type: i32, unit: 9.5367431640625e-09}
    - number: 2
      cob_id_base: 0x280
      entries:
        - {role: force, index: 0x2401, subindex: 1, type: i32, unit: 0.001}
load_cells: {source: drive-analog-input}
