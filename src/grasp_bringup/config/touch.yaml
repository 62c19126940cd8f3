# The demo's `touch` scenario (section V of the paper): finger1 bends until its snake touches
# the block's. Given to every node of the graph after its own defaults, so each node reads its
# section:  <exe> --ros-args --params-file <its defaults> --params-file touch.yaml
# The supervisor gets grasp_supervisor's config/touch.yaml (tasks, fingers, ramps) before
# this file, whose supervisor section only lengthens the calibration's settling.
# Colour ranges are the simulator's (fma_sim_camera Scenario.color_ranges(), seed 0); the demo
# recomputes them for a randomised variant (--seed N).
camera:
  ros__parameters:
    source: sim
    scenario: touch
snake_tracker:
  ros__parameters:
    objects: [finger1, block]
    finger1:
      color_range: [170, 90, 60, 10, 255, 255]    # red
    block:
      color_range: [55, 90, 60, 75, 255, 255]     # green
contact_monitor:
  ros__parameters:
    objects: [finger1, block]
    pairs: []
supervisor:
  ros__parameters:
    # After each calibration pulse the finger must be back at rest before the next chamber
    # is pulsed, or the next gain is measured on a finger still moving back (seen with the
    # default 0.7 s: chamber c measured 0.5 px instead of 4.5 px, and then chosen together
    # with a, which pushed the bolt sideways in every grasp). 1.2 s leaves room for it.
    calibration.settle_s: 1.2
