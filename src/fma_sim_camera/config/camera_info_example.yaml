# An EXAMPLE camera calibration, in the format the ROS `camera_calibration` tool writes and
# camera_info_manager / camera_calibration_parsers read: the shape of a typical 640x480 USB
# webcam's calibration, not a calibration of your camera. Calibrate yours (a checkerboard and
# `ros2 run camera_calibration cameracalibrator`, on a machine with ROS) and point the camera
# node at the result:
#   camera_info_url: file:///abs/path/to/your_camera.yaml    (or package://<pkg>/<path>, or a path)
# This file is installed to share/fma_sim_camera/config, so it is also
#   camera_info_url: package://fma_sim_camera/config/camera_info_example.yaml
image_width: 640
image_height: 480
camera_name: example_webcam
camera_matrix:
  rows: 3
  cols: 3
  data: [628.4, 0.0, 318.7, 0.0, 627.9, 241.3, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0821, -0.1934, 0.0012, -0.0007, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [633.1, 0.0, 318.2, 0.0, 0.0, 632.6, 241.6, 0.0, 0.0, 0.0, 1.0, 0.0]
