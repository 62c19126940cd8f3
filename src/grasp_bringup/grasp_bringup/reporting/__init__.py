"""The run report: a recorded run (any bag of the graph) → figures, tables, pictures, video.

:mod:`bag_data` reads a run's bag (no ROS: rosbags' type store), :mod:`figures` computes the
paper's figures and ours from it, :mod:`plots` draws them, :mod:`video` encodes the debug
video (H.264), :mod:`text` writes ``report.md``, :mod:`machine_load` reads the load the run
was measured under, and :mod:`report` is the ``report`` executable that ties them together.
"""
