# Defaults of every parameter of the supervisor node (grasp_supervisor/parameters.py;
# a test checks that this file repeats them). Scenario files (touch.yaml,
# grasp_extract.yaml, slip.yaml) override only what differs.
# Floats are written with a decimal point here, but an integer is accepted for any of them
# (1 is taken as 1.0, here, with -p and with ros2 param set).
supervisor:
  ros__parameters:
    # ---- general
    niceness: -10             # asked for at start: below 0, ahead of other work (0: as started)
    realtime_priority: 0      # SCHED_FIFO 1-99, opt-in: every process of the graph or none
    # Phases to run in order: calibrate (optional, first), touch, grasp, extract (after grasp)
    tasks: [calibrate, touch]
    # Start the tasks by themselves once every input is live
    autostart: false
    # A finger touches an object when their snakes are closer than this (px)
    contact_threshold_px: 1.0
    # Highest set-point ever commanded (Pa, gauge)
    max_pressure_pa: 150000.0
    # A ramped set-point may lead the measured pressure by at most this (Pa); 0 disables
    max_lead_pa: 20000.0
    # An active phase fails when no complete frame arrived for this long (s)
    vision_timeout_s: 1.0
    # Act on frames in which a needed snake is WARN (degraded); by default they are skipped
    use_degraded_frames: false
    # Re-send the last command when no frame caused a new one for this long (s), so the driver's
    # command watchdog does not vent a held grasp
    keepalive_period_s: 0.2
    # Rate of the timeout and keep-alive checks (Hz)
    tick_rate_hz: 20.0
    # Rate of /supervisor/status between transitions (Hz)
    status_rate_hz: 5.0
    # A /diagnostics status whose name starts with one of these is the driver's
    driver_status_prefixes: [driver, fma_gripper_driver]
    # A /diagnostics status with one of these hardware_ids is the driver's
    driver_hardware_ids: [fma_valve_board]
    # A /snakes/<object> polygon with more points is dropped unread (counted, one warning per
    # topic per 5 s)
    max_polygon_points: 2000
    # ---- calibration
    # Pressure of each calibration pulse (Pa)
    calibration.pulse_pa: 30000.0
    # Duration of each calibration pulse (s)
    calibration.pulse_s: 0.5
    # Vented time after each pulse, to return (s)
    calibration.settle_s: 0.7
    # Chambers must move the finger at least this far towards the target in a pulse (px)
    calibration.min_motion_px: 1.0
    # Cosine between the chambers' motion and the direction to the target needed to use them
    calibration.min_alignment: 0.5
    # Calibration gives up after this (s)
    calibration.timeout_s: 20.0
    # ---- touch
    # Finger that touches (its snake and chambers share the name)
    touch.finger: finger1
    # Object the finger touches
    touch.target: block
    # Chambers to inflate when calibration is skipped or inconclusive
    touch.chambers: [finger1_a]
    # Set-point increase per frame while approaching (Pa)
    touch.ramp_pa_per_frame: 500.0
    # Within this distance (px) the ramp slows down linearly; 0 disables
    touch.slow_zone_px: 10.0
    # Slowest ramp, as a fraction of the full ramp
    touch.slow_fraction: 0.25
    # Touch gives up after this (s)
    touch.timeout_s: 30.0
    # ---- grasp
    # The two fingers that close on the target
    grasp.fingers: [finger1, finger2]
    # Object to grasp (and extract)
    grasp.target: bolt
    # Chambers to inflate when calibration is skipped or inconclusive
    grasp.chambers: [finger1_a, finger2_a]
    # Set-point increase per frame while closing (Pa)
    grasp.ramp_pa_per_frame: 500.0
    # Within this distance (px) the ramp slows down linearly; 0 disables
    grasp.slow_zone_px: 10.0
    # Slowest ramp, as a fraction of the full ramp
    grasp.slow_fraction: 0.25
    # Extra pressure after both contacts, as a fraction of the contact pressure
    grasp.margin_fraction: 0.2
    # Extra pressure after both contacts, added (Pa)
    grasp.margin_pa: 0.0
    # Added to margin_fraction on every regrasp after a slip
    grasp.margin_increase_fraction: 0.25
    # Hold after squeezing before the grasp counts (s)
    grasp.settle_s: 0.5
    # Perturb the fingers after the grasp and check the target moves with them
    grasp.stability_check: false
    # Perturbation: one finger this much more, the other this much less (Pa)
    grasp.stability_delta_pa: 3000.0
    # Duration of the perturbation (s)
    grasp.stability_s: 0.5
    # Largest difference between target and finger motion in the perturbation (px)
    grasp.stability_tolerance_px: 2.0
    # Vented time before a regrasp (s)
    grasp.release_s: 1.0
    # Grasp attempts before the task fails
    grasp.max_attempts: 3
    # Each grasp attempt gives up after this (s)
    grasp.timeout_s: 30.0
    # ---- extract
    # Lift the gripper this high (m)
    extract.lift_height_m: 0.03
    # Lift speed of /arm/z_command (m/s)
    extract.lift_rate_m_s: 0.01
    # Lowering speed before a regrasp (m/s)
    extract.lower_rate_m_s: 0.02
    # The target slipped when its displacement differs from the fingers' by more (px)
    extract.slip_tolerance_px: 3.0
    # A contact has opened when a finger–target distance exceeds this (px)
    extract.contact_open_px: 3.0
    # The fingers must have moved at least this far in the image by the end (px)
    extract.min_rise_px: 3.0
    # Hold at the top, still watching for slip, before done (s)
    extract.hold_s: 0.5
    # Extraction gives up after this (s)
    extract.timeout_s: 20.0
