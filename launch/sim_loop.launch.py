"""
The simulated loop: sim_node + controller_node + bag_recorder, optionally in a namespace.

Usage (a colcon workspace with this package built and sourced)::

    ros2 launch moto_sim_node sim_loop.launch.py
    ros2 launch moto_sim_node sim_loop.launch.py namespace:=bike1 clock_topic:=/bike1/clock
    ros2 launch moto_sim_node sim_loop.launch.py mode:=realtime \
        sim_params_file:=/path/sim.yaml controller_params_file:=/path/controller.yaml

Every topic name of the nodes is relative, so ``namespace`` moves the whole bike
(``/bike1/imu/data``, ...). ``/clock`` is global by ROS convention: a second simulated bike
in the same graph needs its own (``clock_topic:=/bike1/clock``, remapped for every node of
the bike). The parameter files are keyed ``/**`` and so apply in any namespace. The sim is the
time source: the controller and the recorder run with ``use_sim_time`` (default true).
A simulated bike arms itself: the controller gets ``auto_arm: true`` after its parameter file
(on the bike, ``hardware.launch.py`` never arms it: an operator does, with ``bike_operator
arm``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'moto_sim_node'
#: topics the recorder takes, relative (resolved in its namespace); /clock is absolute
RECORDED = ['imu/data', 'odom', 'joint_states', 'moto/command', 'moto/reference_path',
            'moto/reference', 'moto/controller_state', 'ground_truth/odom',
            'ground_truth/state', 'diagnostics', 'tf', 'tf_static', 'robot_description']


def _config(name):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', name])


def generate_launch_description():
    """Return the launch description of the simulated loop."""
    namespace = LaunchConfiguration('namespace')
    use_sim_time = LaunchConfiguration('use_sim_time')
    clock = LaunchConfiguration('clock_topic')
    clock_remap = [('/clock', clock)]
    args = [
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the bike (e.g. bike1); empty: root'),
        DeclareLaunchArgument('sim_params_file', default_value=_config('sim_node.yaml'),
                              description='sim_node parameter file (keyed /**)'),
        DeclareLaunchArgument('controller_params_file',
                              default_value=_config('controller_node.yaml'),
                              description='controller_node parameter file (keyed /**)'),
        DeclareLaunchArgument('recorder_params_file',
                              default_value=_config('bag_recorder.yaml'),
                              description='bag_recorder parameter file (keyed /**)'),
        DeclareLaunchArgument('mode', default_value='lockstep',
                              description='sim_node mode: lockstep or realtime'),
        DeclareLaunchArgument('use_sim_time', default_value='true',
                              description='controller and recorder follow /clock'),
        DeclareLaunchArgument('clock_topic', default_value='/clock',
                              description='the clock of this bike (a second simulated bike '
                                          'in one graph: /<namespace>/clock)'),
        DeclareLaunchArgument('record', default_value='true',
                              description='start bag_recorder'),
        DeclareLaunchArgument('bag', default_value='',
                              description="bag directory ('': rosbag2_<date>-<time>)"),
    ]
    sim = Node(package=PACKAGE, executable='sim_node', name='sim_node', namespace=namespace,
               output='screen',
               parameters=[LaunchConfiguration('sim_params_file'),
                           {'mode': LaunchConfiguration('mode')}],
               remappings=clock_remap)
    controller = Node(package=PACKAGE, executable='controller_node', name='controller_node',
                      namespace=namespace, output='screen',
                      parameters=[LaunchConfiguration('controller_params_file'),
                                  {'use_sim_time': use_sim_time, 'auto_arm': True}],
                      remappings=clock_remap)
    recorder = Node(package=PACKAGE, executable='bag_recorder', name='bag_recorder',
                    namespace=namespace, output='screen',
                    condition=IfCondition(LaunchConfiguration('record')),
                    parameters=[LaunchConfiguration('recorder_params_file'),
                                {'use_sim_time': use_sim_time,
                                 'output': LaunchConfiguration('bag'),
                                 'topics': RECORDED + ['/clock']}],
                    remappings=clock_remap)
    # the recorder first, so that it has subscribed before the lockstep sim publishes sample 0
    return LaunchDescription(args + [recorder, sim, controller])
