"""
Hardware bring-up: controller_node + bag_recorder + robot_state_publisher on the bike's drivers.

Usage (the drivers already running; a colcon workspace with this package built and sourced)::

    ros2 launch moto_sim_node hardware.launch.py \
        imu_topic:=/xsens/imu/data odom_topic:=/ins/odometry \
        joint_states_topic:=/encoders/joint_states command_topic:=/motors/command
    # the same loop against the driver emulator instead of the drivers (a bench check):
    ros2 launch moto_sim_node hardware.launch.py emulator:=true

The controller reads the contract's relative names (``imu/data``, ``odom``, ``joint_states``)
and publishes ``moto/command``; each is remapped onto the driver topic given as a launch
argument (default: the contract's own name, resolved in ``namespace``). The controller runs
with ``sync: latest`` (drivers are not synchronised) on the wall clock (``use_sim_time``
false): a real bike has no ``/clock``. robot_state_publisher publishes the URDF on
``robot_description`` and the joint links on ``/tf`` from the encoders' joint states; the fixed
``base_link -> imu_link`` mount comes on ``/tf_static`` from the URDF. ``odom ->
base_footprint -> base_link`` is the localisation's (the INS driver or robot_localization);
the driver emulator broadcasts it. Docs: README, "Running on the bike".
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import Command, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'moto_sim_node'
#: the contract's names (relative) -> the launch argument that names the driver's topic
DRIVER_TOPICS = (('imu/data', 'imu_topic'), ('odom', 'odom_topic'),
                 ('joint_states', 'joint_states_topic'), ('moto/command', 'command_topic'))


def _share(*parts):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), *parts])


def generate_launch_description():
    """Return the launch description of the hardware bring-up."""
    namespace = LaunchConfiguration('namespace')
    args = [
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the bike; empty: root'),
        DeclareLaunchArgument('controller_params_file',
                              default_value=_share('config', 'controller_node.yaml'),
                              description='controller_node parameter file (keyed /**)'),
        DeclareLaunchArgument('recorder_params_file',
                              default_value=_share('config', 'bag_recorder.yaml'),
                              description='bag_recorder parameter file (keyed /**)'),
        DeclareLaunchArgument('bike', default_value='pocket_bike',
                              description="the controller's model (config/params/<bike>.yaml)"),
        DeclareLaunchArgument('urdf', default_value=_share('urdf', 'pocket_bike.urdf'),
                              description='robot model for robot_state_publisher'),
        DeclareLaunchArgument('imu_topic', default_value='imu/data',
                              description='the IMU driver topic (sensor_msgs/Imu)'),
        DeclareLaunchArgument('odom_topic', default_value='odom',
                              description='the GNSS/INS odometry topic (nav_msgs/Odometry)'),
        DeclareLaunchArgument('joint_states_topic', default_value='joint_states',
                              description='the encoder driver topic (sensor_msgs/JointState)'),
        DeclareLaunchArgument('command_topic', default_value='moto/command',
                              description="the motor driver's command topic "
                                          '(sensor_msgs/JointState)'),
        DeclareLaunchArgument('record', default_value='true', description='start bag_recorder'),
        DeclareLaunchArgument('bag', default_value='',
                              description="bag directory ('': rosbag2_<date>-<time>)"),
        DeclareLaunchArgument('emulator', default_value='false',
                              description='start driver_emulator as the drivers (bench check)'),
    ]
    remaps = [(name, LaunchConfiguration(arg)) for name, arg in DRIVER_TOPICS]
    controller = Node(package=PACKAGE, executable='controller_node', name='controller_node',
                      namespace=namespace, output='screen',
                      parameters=[LaunchConfiguration('controller_params_file'),
                                  {'sync': 'latest', 'use_sim_time': False,
                                   'params_file': LaunchConfiguration('bike')}],
                      remappings=remaps)
    robot_description = ParameterValue(Command(['cat ', LaunchConfiguration('urdf')]),
                                       value_type=str)
    rsp = Node(package='robot_state_publisher', executable='robot_state_publisher',
               name='robot_state_publisher', namespace=namespace, output='screen',
               parameters=[{'robot_description': robot_description}],
               remappings=[('joint_states', LaunchConfiguration('joint_states_topic'))])
    recorder = Node(package=PACKAGE, executable='bag_recorder', name='bag_recorder',
                    namespace=namespace, output='screen',
                    condition=IfCondition(LaunchConfiguration('record')),
                    parameters=[LaunchConfiguration('recorder_params_file'),
                                {'use_sim_time': False, 'output': LaunchConfiguration('bag'),
                                 'topics': ['imu/data', 'odom', 'joint_states', 'moto/command',
                                            'moto/reference_path', 'moto/reference',
                                            'moto/controller_state', 'diagnostics', 'tf',
                                            'tf_static', 'robot_description',
                                            'ground_truth/odom']}],
                    remappings=remaps)
    emulator = Node(package=PACKAGE, executable='driver_emulator', name='driver_emulator',
                    namespace=namespace, output='screen',
                    condition=IfCondition(LaunchConfiguration('emulator')),
                    parameters=[_share('config', 'driver_emulator.yaml'),
                                {'params_file': LaunchConfiguration('bike')}],
                    remappings=remaps)
    return LaunchDescription(args + [recorder, rsp, emulator, controller])
