# Yi and Zhang, Sec. 4.3, second example (Fig. 10): an "8" of two 25 m circles with a strongly
# varying desired speed (3.5-8.5 m/s; the paper's profile is not given).
name: eight_r25_tracking
description: "EIC tracking of the 25 m figure-eight with a varying speed"
plant: {model: lagrangian, params: table1_racing}
controller: {mode: tracking, gains: {eic_preset: paper}}   # the paper's run, its tuning
reference: {type: eight_r25}
start: from_reference
duration: 60.0
noise: {velocity: 0.02, acceleration: 0.005, roll: {deg: 0.3}, yaw: {deg: 0.6}}
seed: 1
