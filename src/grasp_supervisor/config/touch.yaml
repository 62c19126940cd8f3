# Section V of the paper: one finger moves until its snake touches the block's, then holds.
#   supervisor --ros-args --params-file supervisor.yaml --params-file touch.yaml
# Only what differs from supervisor.yaml (the defaults) is here.
supervisor:
  ros__parameters:
    tasks: [calibrate, touch]
    autostart: true
    touch.finger: finger1
    touch.target: block
    # used only if calibration cannot tell which chamber moves finger1 towards the block
    touch.chambers: [finger1_a]
    # the simulated finger needs about 110 kPa to reach the block
    touch.ramp_pa_per_frame: 800.0
    contact_threshold_px: 1.0
