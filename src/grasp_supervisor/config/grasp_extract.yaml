# Section VI of the paper: two fingers close on the bolt, squeeze a margin more, then the arm
# lifts while vision checks that the bolt comes along; a slip releases and regrasps harder.
#   supervisor --ros-args --params-file supervisor.yaml --params-file grasp_extract.yaml
# Also the configuration for the simulator's `slip` scenario (a heavy, slippery bolt).
supervisor:
  ros__parameters:
    tasks: [calibrate, grasp, extract]
    autostart: true
    grasp.fingers: [finger1, finger2]
    grasp.target: bolt
    # used only if calibration cannot tell which chambers close the fingers on the bolt
    grasp.chambers: [finger1_a, finger2_a]
    grasp.margin_fraction: 0.2
    grasp.margin_increase_fraction: 0.25
    grasp.max_attempts: 3
    # the simulated arm reaches z = 0.03 m at most: stay inside its range
    extract.lift_height_m: 0.025
    extract.lift_rate_m_s: 0.01
    contact_threshold_px: 1.0
