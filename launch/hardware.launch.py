"""
Hardware bring-up: controller_node + bag_recorder + robot_state_publisher on the bike's drivers.

Usage (the drivers already running; a colcon workspace with this package built and sourced)::

    ros2 launch moto_sim_node hardware.launch.py \
        imu_topic:=/xsens/imu/data odom_topic:=/ins/odometry \
        joint_states_topic:=/encoders/joint_states command_topic:=/motors/command
    # the same loop against the driver emulator instead of the drivers (a bench check):
    ros2 launch moto_sim_node hardware.launch.py emulator:=true
    # then, in another terminal, when the bike is ready to drive:
    bike_operator arm            # or: python -m moto_sim_node.bike_operator arm

The controller reads the contract's relative names (``imu/data``, ``odom``, ``joint_states``)
and publishes ``moto/command``; each is remapped onto the driver topic given as a launch
argument (default: the contract's own name, resolved in ``namespace``). The controller runs
with ``sync: latest`` (drivers are not synchronised) on the wall clock (``use_sim_time``
false): a real bike has no ``/clock``. robot_state_publisher publishes the URDF on
``robot_description`` and the joint links on ``/tf`` from the encoders' joint states; the fixed
``base_link -> imu_link`` mount comes on ``/tf_static`` from the URDF. ``odom ->
base_footprint -> base_link`` is the localisation's (the INS driver or robot_localization);
the driver emulator broadcasts it. Docs: README, "Running on the bike".

Arming. The controller starts disarmed and does not drive until an operator arms it: this
launch file always passes ``auto_arm: false``, whatever the parameter file says. Arm with
``bike_operator arm`` (the ``moto/arm`` service), stop with ``bike_operator disarm`` or
``bike_operator estop`` (after ``bike_operator release`` it needs a new ``arm``), and watch
its state with ``bike_operator status --follow``; add ``--namespace bike1`` under a namespace.

The controller's model (its ``params_file``), one rule:

1. ``bike:=NAME_OR_PATH`` when given (a name in ``config/params/`` or a path to a YAML file);
2. otherwise the ``params_file`` that your ``controller_params_file`` sets, under a key that
   applies to ``controller_node`` (``/**``, ``/**/controller_node``,
   ``/<namespace>/controller_node``; the last such key in the file wins, as in rcl);
3. otherwise ``pocket_bike``. With ``controller_params_file`` left empty the shipped
   ``config/controller_node.yaml`` is used, and its ``params_file`` (the nodes' default,
   documented there) does not count: the bring-up is for the pocket bike.

The chosen model is given to the controller after the parameter file, with ``sync: latest``,
``use_sim_time: false`` and ``auto_arm: false``, so these are what the node runs with; with
``emulator:=true`` the driver emulator simulates the same bike. A ``controller_params_file``
that does not exist or is not a YAML mapping stops the launch with its path.
"""

import os
import re

from launch import LaunchDescription, Substitution
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import Command, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare
import yaml

PACKAGE = 'moto_sim_node'
CONTROLLER = 'controller_node'
#: the controller's model when neither ``bike`` nor the user's parameter file names one
DEFAULT_BIKE = 'pocket_bike'
#: the contract's names (relative) -> the launch argument that names the driver's topic
DRIVER_TOPICS = (('imu/data', 'imu_topic'), ('odom', 'odom_topic'),
                 ('joint_states', 'joint_states_topic'), ('moto/command', 'command_topic'))


def _share(*parts):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), *parts])


def _key_pattern(key: str):
    """Return the regex of a parameter-file node key (rcl: ``*`` one token, ``**`` any)."""
    tokens = key.strip('/').split('/')
    out = ''
    for tok in tokens:
        if tok == '**':
            out += '(/[^/]+)*'
        else:
            out += '/' + re.escape(tok).replace(r'\*', '[^/]+')
    return re.compile(out + '$')


def file_params_file(path: str, node_fqn: str):
    """
    Return the ``params_file`` that a parameter file gives node ``node_fqn``, or None.

    :param path: the parameter file (``<key>: ros__parameters: ...``)
    :param node_fqn: the node's fully qualified name (``/controller_node``,
        ``/bike1/controller_node``)
    :raises RuntimeError: the file cannot be read or is not a mapping of node keys
    """
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise RuntimeError(f'controller_params_file {path!r}: {exc}') from None
    if not isinstance(data, dict):
        raise RuntimeError(f'controller_params_file {path!r}: not a mapping of node keys '
                           '(expected "/**: ros__parameters: ...")')
    found = None
    for key, entry in data.items():
        params = entry.get('ros__parameters') if isinstance(entry, dict) else None
        if isinstance(params, dict) and 'params_file' in params \
                and _key_pattern(str(key)).match(node_fqn):
            found = params['params_file']
    return None if found is None else str(found)


def controller_model(bike: str, params_path: str, node_fqn: str) -> str:
    """
    Return the controller's model by the rule of this file's docstring.

    :param bike: the ``bike`` argument ('' when not given)
    :param params_path: the user's ``controller_params_file`` ('' when not given)
    :param node_fqn: the controller's fully qualified name
    """
    if bike.strip():
        return bike.strip()
    if params_path.strip():
        found = file_params_file(params_path, node_fqn)
        if found:
            return found
    return DEFAULT_BIKE


def _fqn(namespace: str) -> str:
    ns = '/'.join(p for p in namespace.split('/') if p)
    return f'/{ns}/{CONTROLLER}' if ns else f'/{CONTROLLER}'


class ControllerParamsFile(Substitution):
    """The controller's parameter file: the user's ``controller_params_file``, or the shipped."""

    def __init__(self, given, shipped):
        """
        Keep the two substitutions.

        :param given: the ``controller_params_file`` argument
        :param shipped: the package's ``config/controller_node.yaml``
        """
        super().__init__()
        self._given, self._shipped = given, shipped

    def describe(self) -> str:
        """Return the substitution as ``ros2 launch --print`` shows it."""
        return 'ControllerParamsFile(controller_params_file or config/controller_node.yaml)'

    def perform(self, context) -> str:
        """Return the path of the parameter file to give the controller."""
        given = context.perform_substitution(self._given).strip()
        if given and not os.path.isfile(given):
            raise RuntimeError(f'controller_params_file {given!r}: no such file')
        return given or context.perform_substitution(self._shipped)


class ControllerModel(Substitution):
    """The controller's (and the emulator's) ``params_file``: :func:`controller_model`."""

    def __init__(self, bike, given, namespace):
        """
        Keep the three substitutions.

        :param bike: the ``bike`` argument
        :param given: the ``controller_params_file`` argument
        :param namespace: the ``namespace`` argument
        """
        super().__init__()
        self._bike, self._given, self._namespace = bike, given, namespace

    def describe(self) -> str:
        """Return the substitution as ``ros2 launch --print`` shows it."""
        return 'ControllerModel(bike, else params_file of controller_params_file, else ' \
            f'{DEFAULT_BIKE})'

    def perform(self, context) -> str:
        """Return the model by the rule of this file's docstring."""
        return controller_model(context.perform_substitution(self._bike),
                                context.perform_substitution(self._given),
                                _fqn(context.perform_substitution(self._namespace)))


def generate_launch_description():
    """Return the launch description of the hardware bring-up."""
    namespace = LaunchConfiguration('namespace')
    given_params = LaunchConfiguration('controller_params_file')
    args = [
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the bike; empty: root'),
        DeclareLaunchArgument('controller_params_file', default_value='',
                              description='your controller_node parameter file (keyed /**); '
                                          'empty: the shipped config/controller_node.yaml'),
        DeclareLaunchArgument('recorder_params_file',
                              default_value=_share('config', 'bag_recorder.yaml'),
                              description='bag_recorder parameter file (keyed /**)'),
        DeclareLaunchArgument('bike', default_value='',
                              description="the controller's model (a name in config/params/ "
                                          'or a path); empty: the params_file of '
                                          f'controller_params_file, else {DEFAULT_BIKE}. '
                                          'The emulator simulates the same bike'),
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

    def model():
        return ParameterValue(ControllerModel(LaunchConfiguration('bike'), given_params,
                                              namespace), value_type=str)

    controller = Node(package=PACKAGE, executable=CONTROLLER, name=CONTROLLER,
                      namespace=namespace, output='screen',
                      parameters=[ControllerParamsFile(given_params,
                                                       _share('config', 'controller_node.yaml')),
                                  {'sync': 'latest', 'use_sim_time': False, 'auto_arm': False,
                                   'params_file': model()}],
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
                                {'params_file': model()}],
                    remappings=remaps)
    return LaunchDescription(args + [recorder, rsp, emulator, controller])
