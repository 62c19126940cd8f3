# Defaults of the `camera` node (fma_sim_camera). Load with
#   ros2 run fma_sim_camera camera --ros-args --params-file <this file>
camera:
  ros__parameters:
    niceness: -5              # asked for at start: below 0, ahead of other work (0: as started)
    realtime_priority: 0      # SCHED_FIFO 1-99, opt-in: every process of the graph or none
    source: sim                    # sim | device | file (read-only)
    scenario: touch                # sim: touch, grasp_extract, slip, or a path to a YAML file
    seed: 0                        # sim: 0 = as written, N > 0 = randomised variant N (and noise seed)
    look: ''                       # sim: flat | realistic; '' = the scenario's own (flat in the shipped ones)
    video_device: /dev/video0      # device: V4L2 path or OpenCV index "0"
    file: ''                       # file: video file or image folder
    loop: true                     # file: start again at the end
    framerate: 30.0                # Hz
    image_width: 640               # sim: rendered size; device: requested size
    image_height: 480
    frame_id: camera_optical_frame
    publish_ground_truth: true     # sim: /sim/ground_truth/<object>
    jpeg_quality: 90               # camera/image_raw/compressed (JPEG, only while subscribed)
    fourcc: ''                     # device: e.g. MJPG or YUYV; '' = driver default
    retry_initial: 0.5             # device: first retry delay (s), doubles after each failure
    retry_max: 8.0                 # device: longest retry delay (s)
    camera_info_url: ''            # device, file: calibration YAML (file:///abs.yaml, package://pkg/path.yaml, a path);
                                   # '' = none: an approximate K (see camera_info_example.yaml)
