# Yi and Zhang, Sec. 5.4, first example: eq. (68) path following with the velocity field.
# Start (0, 40) at 0.1 m/s heading east (the path's tangent at tau = 0), beta2 = 100,
# beta1 = 0.0025, the paper's sensor noise. One loop of the path (tau 0..40 s) takes about
# 44 s; 60 s of sim time covers it with the start transient.
name: figure8_path_following
description: "eq. (68) path following from (0, 40) at 0.1 m/s, beta2 = 100, paper noise"
plant: {model: lagrangian, params: table1_racing}
controller:
  mode: path_following
  # the paper's run: its tuning (eic_preset paper) and field as printed (no jerk feedforward)
  gains: {beta1: 0.0025, beta2: 100.0, eic_preset: paper, jerk_feedforward: 0.0}
reference: {type: eq68}
start: {x: 0.0, y: 40.0, yaw: 0.0, v: 0.1, roll: 0.0}
duration: 60.0
noise: {velocity: 0.02, acceleration: 0.005, roll: {deg: 0.3}, yaw: {deg: 0.6}}
seed: 1
