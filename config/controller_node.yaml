# Parameters of controller_node (moto_sim_node/controller_node.py), with their defaults. SI
# units, angles in rad. Floating-point values need a decimal point (ROS 2 parameters are
# statically typed). A bad value stops the node with "cannot start: parameter '<name>': ...".
# Gains, limits, estimator noises and timeouts can be changed while it runs (ros2 param set;
# validated as at start-up; docs/controller_node.md, "Live tuning"); the rest are read-only.
# Use: ros2 run moto_sim_node controller_node --ros-args --params-file config/controller_node.yaml
#      (add -p use_sim_time:=true with sim_node, which publishes /clock)
# How the gains were chosen: docs/controller_node.md, moto_control/eic.py (EICGains),
# moto_control/velocity_field.py (VelocityFieldGains) and docs/errata.md ("Yi and Zhang (2012)").
# Keyed '/**' so it applies whatever the node's namespace or name (a key with the bare node
# name is ignored silently under -r __ns:=/bike1). Keep it for this node only: each node
# refuses parameters it does not declare.
/**:
  ros__parameters:
    mode: path_following          # path_following (velocity field, eqs. 65-67) | tracking (EIC, 43-61)
    # the reference in odom (ENU) numbers as they stand: a type name (eq68, eq69,
    # general_track, eight_r25) or a YAML mapping as a string, e.g.
    # "{type: circle, radius: 40.0, speed: 8.0}" (moto_control/references/spec.py). Refused at
    # start-up if it is not C^4 or is infeasible for the bike (roll, steer, speed, accel.).
    # The default is the pocket bike's figure-8 (config/scenarios/pocket_figure8.yaml); the
    # paper's eq68 runs faster than the pocket bike's 8 m/s top speed: with it, set
    # params_file to table1_racing.
    reference: "{type: lissajous, A_x: 12.0, omega_x: 0.25, A_y: 18.0, omega_y: 0.125}"
    reference_file: ''            # a scenario YAML whose reference: section is used instead
    params_file: pocket_bike      # the controller's model: config/params/<name>.yaml or a path
    rate_hz: 100.0                # control rate [Hz]; in sync exact the sensor rate (estimator dt)
    sync: exact                   # exact (simulator: answer each stamp) | latest (hardware timer)

    # --- EIC option set (moto_control.eic.EIC_PRESETS): bike (the default: every gain and
    # speed knob derived from params_file: poles relative to the bike's capsize rate
    # sqrt(m g h / (m h^2 + I_x)), fades in units of v* = sqrt(k_t l), lateral bound at 0.85
    # of the steering lock, speed along the reference, physical a_ry in the roll row of (58));
    # paper (the eq. 68 tuning of Table 1, which the paper's scenarios name); agile (paper
    # with the eq. 69 options for tight turns at 3.5-5 m/s)
    eic_preset: bike

    # --- EIC gains; 0: from eic_preset. bike: external (51) s^3 + b3 s^2 + b2 s + b1 a triple
    # pole at 0.33 x the capsize rate (Table 1: -1.2 rad/s, pocket bike -1.6), internal (57b)
    # s^2 + a2 s + a1 a double pole at 2.2 x the capsize rate (Table 1: -8, pocket -10.7),
    # inverter (61) beta = 4 (beta g = 39 /s, stable under explicit Euler at 100 Hz up to the
    # 45 deg clamp: beta < 10.2; the node refuses a larger one). paper: b1 1.728, b2 4.32,
    # b3 3.6, a1 64, a2 16, beta 4. Any nonzero value overrides; b3 b2 > b1 (Routh).
    b1: 0.0                       # position gain [1/s^3]
    b2: 0.0                       # velocity gain [1/s^2]
    b3: 0.0                       # acceleration gain [1/s]
    a1: 0.0                       # roll gain [1/s^2]
    a2: 0.0                       # roll-rate gain [1/s]
    beta: 0.0                     # [rad s/m]
    # --- the knobs that govern the envelope; 0: from eic_preset (bike / paper)
    lock_fraction: 0.0            # [1] lateral bound, share of sigma_max v^2 / l (0.85 / 0.35)
    v_blend_width: 0.0            # [m/s] EIC steering fades in over [v*, v* + w] (0.2 v* / 0.5)
    v_lat_lo: 0.0                 # [m/s] lateral demand fades in from (1.2 v* / 1.5)
    v_lat_hi: 0.0                 # [m/s] ... to (1.45 v* / 5.0)
    slip_margin: 0.0              # [1] share of the peak slip the allocation uses (0.95)
    int_boost: 0.0                # [1] low speed: internal (roll) poles times this (bike 1: off)
    v_int_lo: 0.0                 # [m/s] boost below (bike 1.7 v*)
    v_int_hi: 0.0                 # [m/s] no boost above (bike 2.5 v*)
    steer_filter_tau: -1.0        # [s] low speed: steer-rate roll-off, 2 stages (-1: preset; bike 0.03; 0: off)
    v_filter_lo: 0.0              # [m/s] roll-off fully on below (bike 3 v*)
    v_filter_hi: 0.0              # [m/s] no roll-off above (bike 4 v*)
    steer_filter_tau_fast: -1.0   # [s] roll-off time constant from v_filter_lo (-1: preset; bike 0.02)
    v_tau_lo: 0.0                 # [m/s] ... fading from steer_filter_tau over [v_tau_lo, v_filter_lo] (bike 2 v*)
    roll_rate_max: -1.0           # [rad/s] slew limit of phi_e (0: off; -1: preset, off in every preset)
    # refuse a reference outside params_file's operating envelope (python -m
    # moto_control.envelope NAME prints it); exit 2 naming where and which limit
    envelope_check: true

    # --- velocity field (65)-(67), path_following only. beta1, beta2: the paper's eq. (68)
    # values. Larger beta2 slows the path parameter more for a given error (tau' =
    # exp(-beta2 U)): smaller error, lower tau' (Fig. 16; docs/errata.md has the sweep).
    beta1: 0.0025                 # potential gain of (65) [1/m^2]
    beta2: 100.0                  # self-pacing gain of (66)-(67) [1]
    # the printed "h" of (66) is a field gain, h = field_gain * length_scale: the correction
    # -field_gain e for small errors, a 1.2 s time constant with lambda2
    field_gain: 1.0               # [1/s]
    # 10 m instead of the printed 1 m: the printed potential is periodic in the error with
    # period 2 pi m and aliases the along-path error of the 0.1 m/s start (the bike falls at
    # about 6 s); with 10 m, U ~ beta1 |e|^2 / 4 for errors up to ~10 m
    length_scale: 10.0            # [m]
    # progression and feedforward (not in the paper). The agile eq. (69) scenario drives its
    # path at path_v_max = 5 m/s (at tau' = 1 its R = 3.4 m turns ask 8 m/s, 63 deg of roll).
    # jerk_feedforward = 1 (the default): X_d''', X_d'''' of the field's acceleration turning
    # with it; without it the bike settles outside tight turns (docs/errata.md). On eq. (68)
    # it turns velocity noise into jerk (+0.05 m): that scenario sets 0
    path_v_max: 0.0               # [m/s] cap of the path speed |P'| tau'; 0: off
    jerk_feedforward: 1.0         # [1] gain in [0, 1]; 0: X_d''' = X_d'''' = 0 as printed
    # jerk_source path (the default): X_d''', X_d'''' are the path's own jerk and snap (its
    # curvature rate; velocity_field.path_jerk_snap); turning: the field acceleration turning
    # with V (uniform circular motion, no curvature rate: 0.51 m instead of 0.26 m on a
    # pocket-bike slalom). The agile eq. (69) scenario keeps turning (docs/errata.md)
    jerk_source: path

    # --- estimator design noise (1 sigma): the paper's Sec. 5.4 levels; match the sensors'
    noise_roll: 0.005235987755982988    # [rad] 0.3 deg, IMU roll
    noise_yaw: 0.010471975511965976     # [rad] 0.6 deg, IMU and odometry yaw (each)
    noise_velocity: 0.02          # [m/s] odometry twist
    noise_gyro: 0.002             # [rad/s] gyro, each axis (assumed; the paper gives none)

    # --- faults
    stale_timeout: 0.1            # [s] node clock: a sensor silent this long is stale
    brake_decel: 1.0              # [m/s^2] safe command: wheel speeds ramp down, steering held
    diagnostics_period: 1.0       # [s] node clock between periodic /diagnostics
    plant_timeout: 3.0            # [s] wall clock: no sensor sample this long = a silent plant

    # --- realtime deadlines and wake-ups (docs/realtime.md)
    deadline_budget: 0.005        # [s] wall: a step (sample -> command) longer: WARN
    deadline_behind_limit: 0.1    # [s] node clock: the sample answered older than this: ERROR
    evaluation_rate_hz: 0.0       # [Hz] moto/reference, moto/controller_state rate; 0: every step

    # --- the safety supervisor (docs/controller_node.md, "Arming, stopping, falls and faults")
    auto_arm: false               # true: arm at the first good sample set (a simulated bike)
    speed_cap: 0.0                # [m/s] hard cap of every wheel command and the field speed; 0: envelope top speed
    reference_anchor: odom        # odom: as written; bike: the reference starts where the bike engages
    engage_speed: -1.0            # [m/s] armed: engage from this ground speed; -1: envelope v_min; 0: at once
    fall_roll: 0.0                # [rad] fallen past this |roll|; 0: envelope lean cap + 10 deg
    stop_decel: 1.0               # [m/s^2] the stop: balancing down to the lowest speed
    stop_hold_time: 5.0           # [s] the stop: straight at the lowest speed, for the catch
    odom_loss_timeout: 2.0        # [s] odometry lost: dead reckoning, then straight and slow
    encoder_loss_timeout: 0.5     # [s] encoders lost: carried steer angle, then the stop
    stall_time: 0.05              # [s] no control step this long: restart from the measured state
    actuator_check: true          # sync latest: an actuator that does not follow is an ERROR

    # --- identification (docs/identification.md)
    excitation: 0.0               # [rad/s] RMS of the steering-rate multisine while riding; 0: off
    excitation_speed_step: 0.1    # [m/s] with excitation > 0: speed steps on the rear wheel
    excitation_v_full: 3.0        # [m/s] full multisine from this speed on, (speed / this)^2 below
    excitation_f_min: 0.3         # [Hz] lowest multisine frequency
    excitation_f_max: 4.0         # [Hz] highest multisine frequency
    excitation_start: 3.0         # [s] fades in this long after the engagement
    excitation_duration: 0.0      # [s] fades out after this long; 0: until the stop
    model_check: true             # compare the bike's response with params_file's plant
    model_check_warn: 10.0        # [%] response mismatch that is a WARN
