"""What every package of the visual grasping workspace shares, with no ROS in it.

:mod:`~grasp_common.polygons` and :mod:`~grasp_common.collision` (plane geometry, the
collision distance), :mod:`~grasp_common.chambers`, :mod:`~grasp_common.contact_pairs`,
:mod:`~grasp_common.stamps`, :mod:`~grasp_common.qos` (the QoS contract as data) and
:mod:`~grasp_common.dds` (the DDS environment, domain reservation).
"""
