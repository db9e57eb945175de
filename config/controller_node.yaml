# Parameters of controller_node (moto_sim_node/controller_node.py), with their defaults. SI
# units, angles in rad. Floating-point values need a decimal point (ROS 2 parameters are
# statically typed). Every parameter is read-only: it is read once at start-up, and a bad
# value stops the node with "cannot start: parameter '<name>': ...".
# Use: ros2 run moto_sim_node controller_node --ros-args --params-file config/controller_node.yaml
#      (add -p use_sim_time:=true with sim_node, which publishes /clock)
# How the gains were chosen: docs/controller_node.md, moto_control/eic.py (EICGains),
# moto_control/velocity_field.py (VelocityFieldGains) and docs/errata.md ("Seed 002").
# Keyed '/**' so it applies whatever the node's namespace or name (a key with the bare node
# name is ignored silently under -r __ns:=/bike1). Keep it for this node only: each node
# refuses parameters it does not declare.
/**:
  ros__parameters:
    mode: path_following          # path_following (velocity field, eqs. 65-67) | tracking (EIC, 43-61)
    # the reference in odom (ENU) numbers as they stand: a type name (eq68, eq69,
    # general_track, eight_r25) or a YAML mapping as a string, e.g.
    # "{type: circle, radius: 40.0, speed: 8.0}" (moto_control/reference_spec.py). Refused at
    # start-up if it is not C^4 or is infeasible for the bike (roll, steer, speed, accel.).
    reference: eq68
    reference_file: ''            # a scenario YAML whose reference: section is used instead
    params_file: table1_racing    # the controller's model: config/params/<name>.yaml or a path
    rate_hz: 100.0                # control rate [Hz]; in sync exact the sensor rate (estimator dt)
    sync: exact                   # exact (simulator: answer each stamp) | latest (hardware timer)

    # --- EIC external loop (51): s^3 + b3 s^2 + b2 s + b1, a triple pole at -1.2 rad/s
    # (EICGains.from_poles(1.2, 8.0, 4.0)). Chosen by closed-loop sweeps on the eq. (68) start
    # from 0.1 m/s: faster external poles (1.6-3 rad/s) lose the bike in the 2-4 m/s
    # transition, where the steer-rate limit binds. Must be Hurwitz: b3 b2 > b1 (Routh).
    b1: 0.0                       # position gain [1/s^3]; 0: from eic_preset (paper: 1.728)
    b2: 0.0                       # velocity gain [1/s^2]; 0: from eic_preset (paper: 4.32)
    b3: 0.0                       # acceleration gain [1/s]; 0: from eic_preset (paper: 3.6)
    # --- EIC internal (roll) loop (57b): s^2 + a2 s + a1, a double pole at -8 rad/s: 6.7x
    # faster than the external loop and above the 3.7 rad/s capsize rate of the Table 1 bike;
    # internal poles of 8-11 rad/s all work in the sweeps.
    a1: 0.0                       # roll gain [1/s^2]; 0: from eic_preset (paper: 64)
    a2: 0.0                       # roll-rate gain [1/s]; 0: from eic_preset (paper: 16)
    # --- dynamic inverter (61) for the equilibrium roll phi_e of (55): beta g = 39 /s, stable
    # under explicit Euler at 100 Hz (beta dF/dphi dt < 2 with dF/dphi = g sec^2(phi_e) up to
    # the 45 deg clamp: beta < 10.2 at 100 Hz; the node refuses a larger one).
    beta: 0.0                     # [rad s/m]; 0: from eic_preset (4.0)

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
    # progression and feedforward (not in the paper; off here, for eq. 68). The agile eq. (69)
    # scenario drives its path at path_v_max = 5 m/s (at tau' = 1 its R = 3.4 m turns ask
    # 8 m/s, 63 deg of roll) with jerk_feedforward = 1: X_d''', X_d'''' of the field's
    # acceleration turning with it (docs/errata.md, "Eq. (69)"); on eq. (68) the latter
    # turns velocity noise into jerk
    path_v_max: 0.0               # [m/s] cap of the path speed |P'| tau'; 0: off
    jerk_feedforward: 1.0         # [1] gain in [0, 1]; 0: X_d''' = X_d'''' = 0 as printed

    # --- EIC option set (moto_control.eic.EIC_PRESETS): bike (the default since the eic_preset
    # change: gains and fades from params_file), paper, or agile for tight turns at
    # 3.5-5 m/s (eq. 69): the lateral bound follows the roll the steering lock can hold at
    # the speed (8 deg margin) instead of 0.35 of the lock (no tighter than 6.2 m), no lateral
    # jerk beyond it, and the speed command along the reference velocity, not the heading
    eic_preset: bike              # bike (from params_file) | paper (eq. 68 tuning) | agile
    # envelope knobs of the preset; 0 = the preset's value
    lock_fraction: 0.0            # [1] lateral bound: share of the steering lock sigma_max v^2 / l
    v_blend_width: 0.0            # [m/s] the EIC steering fades in over [v*, v* + width]
    v_lat_lo: 0.0                 # [m/s] below: no lateral demand
    v_lat_hi: 0.0                 # [m/s] above: full lateral demand
    slip_margin: 0.0              # [1] share of the peak slip the allocation uses
    envelope_check: true          # refuse a reference outside params_file's operating envelope

    # --- estimator design noise (1 sigma): the paper's Sec. 5.4 levels; match the sensors'
    noise_roll: 0.005235987755982988    # [rad] 0.3 deg, IMU roll
    noise_yaw: 0.010471975511965976     # [rad] 0.6 deg, IMU and odometry yaw (each)
    noise_velocity: 0.02          # [m/s] odometry twist
    noise_gyro: 0.002             # [rad/s] gyro, each axis (assumed; the paper gives none)

    # --- faults
    stale_timeout: 0.1            # [s] node clock: a sensor silent this long is stale
    brake_decel: 1.0              # [m/s^2] safe command: wheel speeds ramp down, steering held
    diagnostics_period: 1.0       # [s] node clock between periodic /diagnostics
