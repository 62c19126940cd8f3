"""The snake algorithm (paper, section IV, and what goes beyond it), with no ROS in it.

Image features and the appearance models (:mod:`features`, :mod:`colour_model`,
:mod:`appearance`), the snake energies and the vectorised greedy step (:mod:`energies`,
:mod:`greedy`; compiled with numba in :mod:`greedy_kernel`, which of the two runs chosen by
:mod:`greedy_backend`), contour upkeep (:mod:`geometry`), initialisation, image motion, the
sub-pixel outline (:mod:`subpixel`) and its refit across the gap where two outlines nearly
touch (:mod:`near_contact`, :mod:`gap_fit`), the per-frame :class:`~tracker.SnakeTracker`, the
tracking verdicts (:mod:`track_status`), the contact monitor (:mod:`contacts`) and the
accuracy scores (:mod:`segmentation_scores`). The ROS adapters (nodes, messages, track_bag)
are the modules one level up.
"""
