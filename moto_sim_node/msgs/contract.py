"""
The topic contract's names: topics and frames, as docs/interface.md gives them (no ROS imports).

Every node takes its names from here. Topic names are relative, so one ``-r __ns:=/bike1``
moves a whole bike; ``/clock`` is global by ROS convention. Frames follow REP 105:
``odom`` -> ``base_footprint`` (the ground contact point C2's planar pose) -> ``base_link``
(the rear frame, rolled) -> ``imu_link``.
"""

__all__ = ['FRAME_BASE_FOOTPRINT', 'FRAME_BASE_LINK', 'FRAME_IMU', 'FRAME_ODOM', 'TOPIC_CLOCK',
           'TOPIC_COMMAND', 'TOPIC_CONTROLLER_STATE', 'TOPIC_DIAGNOSTICS', 'TOPIC_ESTOP',
           'TOPIC_GT_ODOM', 'TOPIC_GT_STATE', 'TOPIC_IMU', 'TOPIC_JOINT_STATES', 'TOPIC_ODOM',
           'TOPIC_REFERENCE', 'TOPIC_REFERENCE_PATH', 'TOPIC_ROBOT_DESCRIPTION', 'TOPIC_STEERING',
           'TOPIC_TF', 'TOPIC_TF_STATIC', 'TOPIC_WHEELS']

# sensors (the bike's drivers or the simulator) and the command (the controller)
TOPIC_IMU = 'imu/data'
TOPIC_ODOM = 'odom'
TOPIC_JOINT_STATES = 'joint_states'
TOPIC_COMMAND = 'moto/command'
TOPIC_ESTOP = 'moto/estop'
# evaluation only: never read by the controller
TOPIC_GT_ODOM = 'ground_truth/odom'
TOPIC_GT_STATE = 'ground_truth/state'
TOPIC_REFERENCE_PATH = 'moto/reference_path'
TOPIC_REFERENCE = 'moto/reference'
TOPIC_CONTROLLER_STATE = 'moto/controller_state'
# infrastructure
TOPIC_CLOCK = '/clock'
TOPIC_DIAGNOSTICS = 'diagnostics'
TOPIC_TF = 'tf'
TOPIC_TF_STATIC = 'tf_static'
TOPIC_ROBOT_DESCRIPTION = 'robot_description'
# ros2_control's forward command controllers (ros2_control_bridge)
TOPIC_STEERING = 'steering_controller/commands'
TOPIC_WHEELS = 'wheel_velocity_controller/commands'

FRAME_ODOM = 'odom'
FRAME_BASE_FOOTPRINT = 'base_footprint'
FRAME_BASE_LINK = 'base_link'
FRAME_IMU = 'imu_link'
