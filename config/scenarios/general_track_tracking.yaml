# Yi and Zhang, Sec. 4.3, first example: EIC trajectory tracking of a general closed track with a
# curvature-dependent speed (the paper's track, ref. [16], is not given: see
# moto_control.references.general_track). Starts on the reference at its speed.
name: general_track_tracking
description: "EIC tracking of the Sec. 4.3 general closed track (about 1.5 km)"
plant: {model: lagrangian, params: table1_racing}
controller: {mode: tracking, gains: {eic_preset: paper}}   # the paper's run, its tuning
reference: {type: general_track}
start: from_reference
duration: 150.0
noise: {velocity: 0.02, acceleration: 0.005, roll: {deg: 0.3}, yaw: {deg: 0.6}}
seed: 1
