# Parameters of sim_node (moto_sim_node/sim_node.py), with their defaults. SI units, angles in
# rad. Floating-point values need a decimal point (ROS 2 parameters are statically typed).
# Use: ros2 run moto_sim_node sim_node --ros-args --params-file config/sim_node.yaml
# Keyed '/**' so it applies whatever the node's namespace or name (a key with the bare node
# name is ignored silently under -r __ns:=/bike1). Keep it for this node only: each node
# refuses parameters it does not declare.
/**:
  ros__parameters:
    model: lagrangian             # lagrangian | multibody (11 DoF, servo and wheel-speed loops)
    params_file: ''               # config/params/<name>.yaml or a path; '' = the model's default
                                  # (lagrangian: pocket_bike, multibody: nehaoua_2013)
    mode: realtime                # realtime | lockstep
    rate_factor: 1.0              # realtime: sim seconds per wall second [1]
    rate_hz: 100.0                # sensor and control rate [Hz], a whole number of plant steps
    # initial state in odom (ENU, REP 103); also the target of ~/reset
    x0: 0.0                       # [m] east
    y0: 0.0                       # [m] north
    yaw0: 0.0                     # [rad] counter-clockwise from east
    v0: 0.1                       # [m/s] the paper's start speed
    roll0: 0.0                    # [rad] positive right side down
    curvature0: 0.0               # [1/m] path curvature of C2, + left; nonzero: start in the
                                  # plant's steady turn at v0 (roll0 then 0; lagrangian only)
    # sensor noise standard deviations (Yi and Zhang, Sec. 5.4, where given)
    noise_velocity: 0.02          # [m/s] /odom twist linear x, y
    noise_acceleration: 0.005     # [m/s^2] /imu/data specific force, each axis
    noise_roll: 0.005235987755982988    # [rad] 0.3 deg, /imu/data roll
    noise_yaw: 0.010471975511965976     # [rad] 0.6 deg, /imu/data and /odom yaw
    noise_angular_velocity: 0.0   # [rad/s] /imu/data angular velocity, each axis
    noise_yaw_rate: 0.0           # [rad/s] /odom twist angular z
    noise_position: 0.0           # [m] /odom position x, y
    noise_steer: 0.0              # [rad] /joint_states steering position
    noise_steer_rate: 0.0         # [rad/s] /joint_states steering velocity
    noise_wheel_speed: 0.0        # [rad/s] /joint_states wheel velocities
    seed: 0                       # noise seed [1]
    command_timeout: 0.5          # [s] sim time without a good command before the failsafe
    command_max_age: 0.1          # [s] realtime: a command stamped further back is late, not applied
    failsafe_brake_decel: 1.0     # [m/s^2] failsafe braking (steering held)
    start_time: 0.0               # [s] sim time of sample 0
    lockstep_wall_timeout: 2.0    # [s] wall; then the pending sample is re-published once
    lockstep_min_subscribers: 1   # subscribers per sensor topic before sample 0 (lockstep)
    diagnostics_period: 1.0       # [s] sim time between periodic /diagnostics
    publish_joint_tf: true        # tf of the joint links (false: a robot_state_publisher does it)
    # --- realtime deadlines and wake-ups (docs/realtime.md)
    deadline_budget: 0.005        # [s] wall: realtime sample later than this past its time: WARN
    deadline_behind_limit: 0.1    # [s] wall: realtime pacing behind by more: ERROR
    evaluation_rate_hz: 0.0       # [Hz] ground_truth/* rate; 0: every sample
