# The product's own bike: EIC tracking of the ISO 3888-1 double lane change scaled by 0.5
# (sections 7.5/15/12.5/12.5/7.5 m, 1.75 m offset) at 4 m/s.
name: pocket_double_lane_change
description: "pocket bike: EIC tracking of an ISO 3888-1 double lane change (x0.5) at 4 m/s"
plant: {model: lagrangian, params: pocket_bike}
controller: {mode: tracking}
reference: {type: double_lane_change, speed: 4.0, scale: 0.5}
start: from_reference
duration: 13.5
seed: 1
