# Yi and Zhang, Sec. 5.4, second example: the agile eq. (69) "8" (turns of about 3 m radius).
# Start (0, 15) at 0.1 m/s, beta2 = 80, beta1 = 0.00825, the paper's noise.
# Also (docs/errata.md, "Eq. (69)"): the path driven at path_v_max = 5 m/s (at tau' = 1 its
# R = 3.4 m turns ask 8 m/s and 63 deg of roll; the steering lock holds R = 3.4 m with 8 deg
# of roll to spare from 3.45 m/s), the turning field's jerk feedforward, and the agile EIC
# preset (lateral bound from the lock's roll, speed along the reference). One loop of the
# path (tau 0 -> 8 s) takes about 21 s.
name: agile_figure8
description: "eq. (69) agile path following from (0, 15) at 0.1 m/s, beta2 = 80"
plant: {model: lagrangian, params: table1_racing}
controller:
  mode: path_following
  gains: {beta1: 0.00825, beta2: 80.0, path_v_max: 5.0, jerk_feedforward: 1.0, jerk_source: turning,
          eic_preset: agile}
reference: {type: eq69}
start: {x: 0.0, y: 15.0, yaw: 0.0, v: 0.1, roll: 0.0}
duration: 30.0
noise: {velocity: 0.02, acceleration: 0.005, roll: {deg: 0.3}, yaw: {deg: 0.6}}
seed: 1
