# The product's own bike: path following of a Lissajous figure-8 of amplitudes 12 m x 18 m
# (path speeds 1.5-3.75 m/s at tau' = 1, R = 3.0 m at the slow ends), started on the path
# at its speed, with the paper's sensor noise.
name: pocket_figure8
description: "pocket bike: velocity-field path following of a 24 m x 36 m figure-8"
plant: {model: lagrangian, params: pocket_bike}
controller: {mode: path_following}
reference: {type: lissajous, A_x: 12.0, omega_x: 0.25, A_y: 18.0, omega_y: 0.125}
start: from_reference
duration: 60.0
seed: 1
