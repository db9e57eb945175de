# controller_node parameters of the excitation ride on the pocket bike, the ride `identify`
# turns into the bike's parameter set (docs/identification.md). Ride it after the first ride:
#   ros2 launch moto_sim_node hardware.launch.py controller_params_file:=<this file>
# The first ride's safety rules hold: it starts disarmed, arms by bike_operator, and any stop
# (e-stop, disarm, a fault) ends the excitation with the ride. Every value is refused at
# start-up, naming it, if it is wrong.
/**:
  ros__parameters:
    params_file: pocket_bike      # the controller's model: your measured set (a path works)
    sync: latest                  # the drivers are not synchronised
    rate_hz: 100.0
    mode: path_following
    # a compact "8" (two 6 m loops, centres 16 m apart: a 30 m x 12 m lot), speeds 2.5-4 m/s
    reference: "{type: eight_r25, radius: 6.0, center_distance: 16.0, transition: 3.0, v_mean: 3.25, v_amplitude: 0.75}"
    reference_anchor: bike        # the 8 starts where the bike engages, along its heading
    path_v_max: 4.0               # [m/s] cap of the path speed
    speed_cap: 4.5                # [m/s] hard cap: no command and no approach asks more
    engage_speed: -1.0            # [m/s] -1: the envelope's lowest speed
    excitation: 0.4               # [rad/s] RMS of the steering-rate multisine; 0: off
    excitation_v_full: 3.0        # [m/s] full multisine from here on, (v / this)^2 below
    excitation_speed_step: 0.1    # [m/s] speed steps on the rear wheel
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
