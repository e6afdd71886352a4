"""hdd_spindle_sim: a virtual spindle test rig for hard-disk-drive spindle systems.

The physics follows J.P. Yang and S.X. Chen, "Vibration predictions and verifications of disk drive
spindle system with ball bearings", Computers & Structures 80 (2002) 1409-1418.

Layers (imports only point downward): ``nodes -> io, analysis -> solve -> model -> config``.
Only :mod:`hdd_spindle_sim.nodes` imports ``rclpy``.
"""

__version__ = "0.1.0"
