# controller_node parameters of the first ride on the pocket bike (README, "Running on the
# bike"); launch with
#   ros2 launch moto_sim_node hardware.launch.py controller_params_file:=<this file>
# Every value is refused at start-up, naming it, if it is wrong.
/**:
  ros__parameters:
    params_file: pocket_bike      # the controller's model: your measured set (a path works)
    sync: latest                  # the drivers are not synchronised
    rate_hz: 100.0
    mode: path_following          # the velocity field paces itself along the path
    reference: "{type: circle, radius: 15.0, speed: 2.5}"   # a wide circle, slow
    reference_anchor: bike        # the circle starts where the bike engages, along its heading
    path_v_max: 2.5               # [m/s] cap of the path speed
    speed_cap: 3.0                # [m/s] hard cap: no command and no approach asks more
    engage_speed: -1.0            # [m/s] -1: the envelope's lowest speed (1.25 m/s here)
    stale_timeout: 0.25           # [s] five periods of the 20 Hz GNSS
    odom_loss_timeout: 2.0        # [s] dead reckoning, then straight and slow
    stop_decel: 1.0               # [m/s^2] the stop: balancing down to the lowest speed
    stop_hold_time: 5.0           # [s] at the lowest speed, straight, for the catch
    brake_decel: 1.0              # [m/s^2] the last brake, steering centred
    envelope_check: true          # refuse a reference outside the bike's envelope
    noise_roll: 0.005             # [rad] from the IMU's datasheet / a static recording
    noise_yaw: 0.01               # [rad]
    noise_velocity: 0.05          # [m/s] the GNSS/INS speed noise
    noise_gyro: 0.002             # [rad/s]
