# The demo's `touch` scenario (section V of the paper): finger1 bends until its snake touches
# the block's. Given to every node of the graph after its own defaults, so each node reads its
# section:  <exe> --ros-args --params-file <its defaults> --params-file touch.yaml
# The supervisor also gets grasp_supervisor's config/touch.yaml (tasks, fingers, ramps).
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
