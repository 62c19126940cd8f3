"""The run report: a recorded run (any bag of the graph) → figures, tables, pictures, video.

:mod:`bag_data` reads a run's bag (no ROS: rosbags' type store), :mod:`figures` computes the
paper's figures and ours from it, :mod:`plots` draws them, :mod:`text` writes ``report.md``,
and :mod:`report` is the ``report`` executable that ties them together.
"""
