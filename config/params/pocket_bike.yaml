# Rutgers-style autonomous pocket bike (seed 002, Fig. 1): a ~50 kg minibike with steering and
# wheel-speed actuators. No published parameter set exists; every value is an estimate and its
# basis is given below. Measure and replace them for a real bike.
name: pocket_bike
sources:
  m: "stock pocket bike 25-28 kg (typical 49 cc minibike spec sheets) + ~22 kg of battery, steering servo, computer and IMU"
  l: "0.95 m: within the 0.9-1.0 m range of seed-notes; typical minibike wheelbase 0.72-1.0 m"
  b: "0.45 m: slightly rear-biased static split (47% front), as for a minibike with rear engine"
  h: "0.35 m: frame and battery low between the wheels"
  r: "0.141 m: 90/65-6.5 tyre, diameter = 0.165 + 2*0.0585 m"
  xi: "24 deg caster, typical of minibike forks"
  l_t: "0.06 m trail, scaled from 0.15 m racing trail by the wheel radius ratio (~0.47) and rounded"
  J_s: "0.05 kg m^2: fork + 3 kg front wheel about the steering axis"
  I_x: "1.1 kg m^2: roll radius of gyration about G of 0.15 m"
  C_d: "0.5 * 1.2 * 0.9 * 0.3 m^2 = 0.16; rounded to 0.15 (no rider)"
  tyres: >-
    Stiffness per unit load scaled from Table 1 (normalised cornering 15 /rad, camber
    0.77 /rad, longitudinal 26) down to small, soft minibike tyres: 12 /rad, 0.8 /rad and 15
    at F_z0 = 245 N (static rear load). Peaks and tails as Table 1 / Sec. 5.1.
  actuators: "hobby-grade steering servo (~3 rad/s, 30 deg stop); rear hub-motor wheel-speed loop"
  front_passive: >-
    true: the Rutgers pocket bike of seed 002 (Fig. 1) "is rear-wheel driving and steering
    and velocity control are the control inputs" (Sec. 2): its only inputs are the steering
    and the rear-wheel speed. The front wheel has no brake and no
    motor: it rolls freely and /moto/command names only steering and rear_wheel.
m: 50.0
b: 0.45
l: 0.95
l_t: 0.06
h: 0.35
xi: {deg: 24.0}
r: 0.141
J_s: 0.05
I_x: 1.1
C_d: 0.15
F_z0: 245.0
k_lambda: 3675.0
k_gamma: 2940.0
k_phi: 196.0
lam_sm: 0.1
lam_smax: 0.3
alpha_s: 0.8
lam_gm: 0.10510424
lam_gmax: 0.31531272
alpha_g: 0.9
coupled: 1.0
a_1: -1.6666666666666667
a_2: -2.0
a_3: 10.0
sigma_g: 0.1
v_reg: 0.3
tau_lt: 0.03
steer_max: {deg: 30.0}
steer_rate_max: 3.0
tau_steer: 0.02
steer_dynamic: 0.0
K_servo_p: 150.0
K_servo: 15.0
tau_s_max: 4.0
tau_wheel: 0.05
wheel_acc_max: 300.0
omega_max: 200.0
dt: 0.001
roll_limit: {deg: 60.0}
imu_x: 0.3
imu_z: 0.3
front_passive: true
# Operating envelope (moto_control.envelope): the limits a reference may ask for. Computed
# from the values above; the two that no other value gives, with their basis:
_envelope:
  # top speed: stock 49 cc pocket bikes do 35-45 km/h with a 25 kg rider-less frame; with
  # the ~22 kg of computer and batteries and a hub motor, 8 m/s (29 km/h) is the design speed
  v_max: 8.0
  # footpegs about 0.15 m above the ground and 0.21 m out from the centre plane: they touch
  # at atan(0.15 / 0.21) = 35.5 deg of lean
  lean_clearance: {deg: 35.0}
