# The default CAN wiring of the hexapod: six CiA 402 servo drives on one 1 Mbit/s classic CAN bus,
# the leg load cells' amplifiers wired to the drives' analog inputs. Node IDs, PDO maps and scale
# factors are ASSUMPTIONS for a typical installation; replace them with the drives' DCF values.
#
# Feedback: the drives' analog inputs oversample the cells and send two filtered values instead
# of one sample (engine.machine.CellAmplifier): a first-order low-pass with the strut's
# tau = c_s/k_s (written at bring-up to 0x2402) and the sinc2 (triangle) mean over the last two
# periods. One sample a cycle aliases the legs' 300-700 Hz modes, and the estimator fed with it
# fails the paper's cases on a plant that resolves them (docs/step-halving.md). The statusword
# travels in an event-driven TPDO2 (on change, at least every 500 ms), so that TPDO1 carries the
# position and both forces in 8 bytes.
#
# Bus budget (engine/can/budget.py, worst-case bit stuffing): SYNC (55 bits) + 6 command frames of
# 6 bytes (115 bits) + 6 feedback frames of 8 bytes (135 bits) = 1555 bits = 1.555 ms per cycle;
# with 6 heartbeats every 100 ms (0.4 %) and 6 statusword frames every 500 ms (0.1 %) the 80 %
# limit allows 511 Hz; the default rate is 510.2 Hz (period 1.96 ms, a whole number of 10 us). A
# velocity feed-forward in the command frame (8 bytes) would cost 120 us and bring it to 475 Hz,
# so the drives derive it from the set-point difference, as CSP drives do when 0x60B1 is unmapped.
name: hexatest-can-default
interface: socketcan        # the edge builds the python-can bus; tests pass a virtual one
channel: can0
bitrate: 1000000
fd: false                   # true: CAN FD budget with data_bitrate (canopen frames stay <= 8 bytes)
data_bitrate: 5000000
max_bus_load: 0.8
control_rate_hz: null       # null: the highest rate that fits (510.2 Hz here)
sync_cob_id: 0x80
master_node_id: 127
heartbeat:
  producer_ms: 100          # every node's 0x1017
  consumer_timeout_ms: 300  # a node silent this long is lost
missing_pdo_cycles: 3       # consecutive cycles without a feedback PDO before the machine faults
feedback_timeout_ms: 10.0   # longest wait for one cycle's feedback in read()
sdo_timeout_s: 0.5
drives:
  node_ids: [1, 2, 3, 4, 5, 6]     # leg i is node_ids[i]
  mode: csp
  rpdo:
    - number: 1
      cob_id_base: 0x200           # predefined connection set: RPDO1 = 0x200 + node ID
      entries:
        - {role: controlword, index: 0x6040, type: u16}
        - {role: target_position, index: 0x607A, type: i32, unit: 9.5367431640625e-09}  # m/count: 10 mm lead / 2^20
  tpdo:
    - number: 1
      cob_id_base: 0x180           # TPDO1 = 0x180 + node ID, every SYNC
      entries:
        - {role: position_actual, index: 0x6064, type: i32, unit: 9.5367431640625e-09}
        - {role: force_lowpass, index: 0x2401, subindex: 2, type: i16, unit: 1.52587890625}  # N/count: ±50 kN in 16 bits
        - {role: force_sinc2, index: 0x2401, subindex: 3, type: i16, unit: 1.52587890625}
    - number: 2
      cob_id_base: 0x280           # TPDO2 = 0x280 + node ID, on change
      transmission: event
      event_timer_ms: 500
      entries:
        - {role: statusword, index: 0x6041, type: u16}
  homing:
    required: true
    method: 35                      # on the present position: the machine powers up at home
    timeout_s: 5.0
load_cells:
  source: drive-analog-input
