# The simulator's `slip` scenario: a heavy, slippery bolt. The first, gentle grasp is expected
# to slip during extraction; every regrasp squeezes a larger margin, and more attempts are
# allowed than for grasp_extract.
#   supervisor --ros-args --params-file supervisor.yaml --params-file slip.yaml
supervisor:
  ros__parameters:
    tasks: [calibrate, grasp, extract]
    autostart: true
    grasp.fingers: [finger1, finger2]
    grasp.target: bolt
    grasp.chambers: [finger1_a, finger2_a]
    grasp.margin_fraction: 0.2
    grasp.margin_increase_fraction: 0.5
    grasp.max_attempts: 5
    extract.lift_height_m: 0.025
    extract.lift_rate_m_s: 0.01
