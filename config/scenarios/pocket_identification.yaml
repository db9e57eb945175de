# The excitation ride of the pocket bike, for `identify` (docs/identification.md).
#
# Path following of a compact "8" (two 6 m loops, centres 16 m apart: a 30 m x 12 m lot) at
# speeds that sweep 2.5-4 m/s twice per lap (so the ride holds three speeds and more), with
# the controller's identification excitation on top: a steering-rate multisine (0.3-4 Hz,
# 0.4 rad/s RMS from 3 m/s on, scaled by (v / 3 m/s)^2 below: the same roll excitation at
# every speed) and +-0.1 m/s speed steps, faded in after 3 s. The controller keeps
# balancing and following the course; the excitation stops with any stop. The same
# parameters ride it on the bike (hardware.launch.py with the same controller parameters).
# Record it, then: identify BAG --initial pocket_bike --out my_bike.yaml
name: pocket_identification
description: "pocket bike: the excitation ride for identification (a compact 8 with steering excitation and speed steps)"
plant: {model: lagrangian, params: pocket_bike}
controller: {mode: path_following, gains: {excitation: 0.4, excitation_speed_step: 0.1}}
reference: {type: eight_r25, radius: 6.0, center_distance: 16.0, transition: 3.0, v_mean: 3.25,
            v_amplitude: 0.75}
start: from_reference
duration: 120.0
seed: 1
