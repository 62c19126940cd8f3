# The demo's `slip` scenario: as grasp_extract with a heavy, slippery bolt (80 g, mu 0.4).
# The first, gentle grasp slips during extraction; a regrasp with more margin lifts it.
# Given to every node after its own defaults (see touch.yaml); the supervisor gets
# grasp_supervisor's config/slip.yaml before it.
camera:
  ros__parameters:
    source: sim
    scenario: slip
snake_tracker:
  ros__parameters:
    objects: [finger1, finger2, bolt]
    finger1:
      color_range: [170, 90, 60, 10, 255, 255]    # red
    finger2:
      color_range: [102, 90, 60, 122, 255, 255]   # blue
    bolt:
      color_range: [14, 90, 60, 34, 255, 255]     # yellow
contact_monitor:
  ros__parameters:
    objects: [finger1, finger2, bolt]
    pairs: []
supervisor:
  ros__parameters:
    # After each calibration pulse the finger must be back at rest before the next chamber
    # is pulsed, or the next gain is measured on a finger still moving back (seen with the
    # default 0.7 s: chamber c measured 0.5 px instead of 4.5 px, and then chosen together
    # with a, which pushed the bolt sideways in every grasp). 1.2 s leaves room for it.
    calibration.settle_s: 1.2
