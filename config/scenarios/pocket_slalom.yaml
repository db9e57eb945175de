# The product's own bike: EIC tracking of a slalom at 3 m/s, +/-0.6 m over a 10 m wavelength
# (peak curvature 0.22 /m, R = 4.5 m: 12 deg of lean), three full cycles between two ramps of
# 1.5 wavelengths (no harsher than the cycles) and 10 m straights: 80.7 m, 26.9 s.
name: pocket_slalom
description: "pocket bike: EIC tracking of a 3-cycle slalom at 3 m/s"
plant: {model: lagrangian, params: pocket_bike}
controller: {mode: tracking}
reference: {type: slalom, speed: 3.0, amplitude: 0.6, wavelength: 10.0, cycles: 3.0}
start: from_reference
duration: 27.0
seed: 1
