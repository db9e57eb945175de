# The eq. (68) path following of figure8_path_following.yaml on the 11-DoF multibody plant
# (Nehaoua et al. 2013). The controller is unchanged and keeps its Lagrangian design model:
# nehaoua_2013_eic, a Lagrangian set with the multibody bike's mass and geometry (its sources
# say how each value was taken from the multibody plant). The plant is not tuned to suit the
# controller. Same start, gains, noise and seed as the Lagrangian-plant run.
name: figure8_multibody
description: "eq. (68) path following on the multibody plant, beta2 = 100, paper noise"
plant: {model: multibody, params: nehaoua_2013}
controller:
  mode: path_following
  params: nehaoua_2013_eic
  # the paper's run: its tuning (eic_preset paper) and field as printed (no jerk feedforward)
  gains: {beta1: 0.0025, beta2: 100.0, eic_preset: paper, jerk_feedforward: 0.0}
reference: {type: eq68}
start: {x: 0.0, y: 40.0, yaw: 0.0, v: 0.1, roll: 0.0}
duration: 60.0
noise: {velocity: 0.02, acceleration: 0.005, roll: {deg: 0.3}, yaw: {deg: 0.6}}
seed: 1
