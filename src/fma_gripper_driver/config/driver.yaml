# Defaults of the `driver` node (fma_gripper_driver). Load with
#   ros2 run fma_gripper_driver driver --ros-args --params-file config/driver.yaml
# Pressures are gauge pascals; times are seconds.
driver:
  ros__parameters:
    niceness: -15             # asked for at start: below 0, ahead of other work (0: as started)
    realtime_priority: 0      # SCHED_FIFO 1-99, opt-in: every process of the graph or none
    backend: sim              # sim | serial | can
    port: /dev/ttyUSB0        # serial: a pyserial URL (/dev/ttyUSB0, a pty, socket://host:port, loop://)
    baudrate: 115200
    can_interface: socketcan  # can: python-can interface (socketcan for real boards)
    can_channel: can0
    can_bitrate: 500000
    max_pressure_pa: 250000.0     # set-points clamped to [0, this] (and to the board's own limit)
    command_timeout: 1.0          # vent when no command for this long (publish commands faster!)
    max_rate_pa_per_s: 500000.0   # set-point rate limit (venting is immediate)
    state_rate: 50.0              # Hz, fma/state
    loop_rate: 50.0               # Hz, control loop
    diagnostics_rate: 2.0         # Hz, /diagnostics
    time_constant: 0.15           # sim: first-order chamber time constant
    supply_pressure_pa: 300000.0  # sim: supply pressure (upper bound of any chamber)
    vent_rate_pa_per_s: 1000000.0 # sim: pressure drop of a vented chamber
    board_max_pa: 250000          # sim: the simulated board's own set-point limit
    heartbeat_period: 0.1         # serial/can: heartbeat when idle (board watchdog: 0.5 s)
    ack_timeout: 0.1              # serial: ACK wait before a resend
    max_retries: 3                # serial: resends before the link counts as lost
    link_timeout: 0.5             # link lost after this long without board state
    reconnect_backoff_min: 0.2    # reconnect back-off, doubling up to the maximum
    reconnect_backoff_max: 5.0
    start_enabled: true           # accept commands from the start
