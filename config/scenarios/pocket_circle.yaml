# The product's own bike: EIC tracking of a 5 m circle at 3 m/s (10 deg of lean), started in
# the plant's own steady turn (start: from_reference on a curve), with the paper's noise.
name: pocket_circle
description: "pocket bike: EIC tracking of a 5 m circle at 3 m/s"
plant: {model: lagrangian, params: pocket_bike}
controller: {mode: tracking}
reference: {type: circle, radius: 5.0, speed: 3.0}
start: from_reference
duration: 40.0
seed: 1
