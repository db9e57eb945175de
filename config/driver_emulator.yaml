# Parameters of driver_emulator (moto_sim_node/driver_emulator.py): the plant as the bike's
# drivers present it. SI units. Every parameter is read-only (read once at start-up). Table
# with ranges: DRIVER_EMULATOR_PARAMETERS in moto_sim_node/runtime/parameters.py. Keyed '/**' so it
# applies in any namespace; keep it for this node only (each node refuses parameters it does
# not declare).
# Use: ros2 run moto_sim_node driver_emulator --ros-args --params-file config/driver_emulator.yaml
/**:
  ros__parameters:
    model: lagrangian             # lagrangian | multibody
    params_file: pocket_bike      # config/params/<name>.yaml or a path
    imu_rate: 200.0               # imu/data [Hz]; the plant step rate (1/dt) divided by a whole number
    encoder_rate: 50.0            # joint_states (wheel and steering encoders) [Hz]
    odom_rate: 20.0               # odom (GNSS/INS) [Hz]
    sensor_latency: 0.005         # stamp to publication [s]
    sensor_jitter: 0.001          # + U(0, jitter) [s]
    drop_probability: 0.01        # a sample is never published [1]
    command_latency: 0.005        # command arrival to the motors [s]
    command_jitter: 0.001         # + U(0, jitter) [s]
    motor_timeout: 0.1            # motor driver watchdog: no command this long -> hold, brake [s]
    brake_decel: 1.0              # watchdog braking [m/s^2]
    rate_factor: 1.0              # plant seconds per wall second [1]
    x0: 0.0                       # [m] east
    y0: 0.0                       # [m] north
    yaw0: 0.0                     # [rad] counter-clockwise from east
    v0: 0.1                       # [m/s]
    curvature0: 0.0               # [1/m]; nonzero: the plant's own steady turn at v0
    seed: 0                       # noise, jitter and drops [1]
    push_off_speed: 0.0           # [m/s] > 0: at rest on the stand, pushed off at this speed when released
    faults: ''                    # injected faults (YAML flow list; moto_sim_node.logic.fault_injection)
