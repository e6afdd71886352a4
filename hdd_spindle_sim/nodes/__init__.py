"""ROS 2 nodes of the virtual spin-up rig (the only package that imports rclpy).

``simulation`` (executable ``spindle_sim``), ``sweep``, ``analyzer`` and ``recorder``; each module has
``main(args=None)`` and runs with ``python -m hdd_spindle_sim.nodes.<module> --ros-args ...``.
Shared pieces: :mod:`._qos` (QoS profiles and the graph's topic table), :mod:`._params`
(parameter descriptors -> configs, validation, busy-time statistics).
"""
