# A single 3.4 m lane change at 8 m/s: 60 m straight, +/-0.4 rad arcs of 60 m radius (each
# blended to C4 over 10 m), 80 m straight. EIC tracking from on the path.
name: lane_change
description: "EIC tracking of a lane change at 8 m/s"
plant: {model: lagrangian, params: table1_racing}
controller: {mode: tracking}
reference:
  type: straights_arcs
  speed: 8.0
  closed: false
  transition: 10.0
  items:
    - line: 60.0
    - arc: {radius: 60.0, angle: 0.4}
    - arc: {radius: 60.0, angle: -0.4}
    - line: 80.0
start: from_reference
duration: 23.0
noise: {velocity: 0.02, acceleration: 0.005, roll: {deg: 0.3}, yaw: {deg: 0.6}}
seed: 1
