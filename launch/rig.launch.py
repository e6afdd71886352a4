"""Launch the whole rig on a real ROS 2 install: ros2 launch hdd_spindle_sim rig.launch.py params:=<file>.

The parameter file (config/params_example1.yaml or params_example2.yaml) names the rig config and the
output paths. Without a ROS install use ``hdd-spindle-rig run CONFIG --out DIR`` (rig.launcher.run_rig).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    params = LaunchConfiguration("params")
    default = PathJoinSubstitution([FindPackageShare("hdd_spindle_sim"), "config", "params_example1.yaml"])
    nodes = [Node(package="hdd_spindle_sim", executable=exe, name=name, parameters=[params], output="screen")
             for exe, name in (("recorder", "recorder"), ("analyzer", "analyzer"), ("sweep", "sweep"),
                               ("spindle_sim", "spindle_sim"))]
    return LaunchDescription([DeclareLaunchArgument("params", default_value=default), *nodes])
