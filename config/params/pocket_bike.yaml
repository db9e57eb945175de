# Rutgers-style autonomous pocket bike (Yi and Zhang 2012, Fig. 1): a ~50 kg minibike with
# steering and wheel-speed actuators. No published parameter set exists; every value is an
# estimate and its basis is given below. Measure and replace them for a real bike
# (docs/your_bike.md). SI units; angles in rad or as {deg: x}. Each key's comment: its meaning
# [unit]; paper: its symbol in Yi and Zhang (2012).
name: pocket_bike
sources:
  m: "stock pocket bike 25-28 kg (typical 49 cc minibike spec sheets) + ~22 kg of battery, steering servo, computer and IMU"
  l: "0.95 m: within 0.9-1.0 m; typical minibike wheelbase 0.72-1.0 m"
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
    true: the Rutgers pocket bike of Yi and Zhang (2012, Fig. 1) "is rear-wheel driving and steering
    and velocity control are the control inputs" (Sec. 2): its only inputs are the steering
    and the rear-wheel speed. The front wheel has no brake and no
    motor: it rolls freely and /moto/command names only steering and rear_wheel.
m: 50.0                    # mass of the bike (the paper: rear frame with wheels, the model's one body) [kg]; paper: m
b: 0.45                    # horizontal distance C2 -> G [m]; paper: b
l: 0.95                    # wheelbase C1C2 [m]; paper: l
l_t: 0.06                  # mechanical trail [m]; paper: l_t
h: 0.35                    # height of G [m]; paper: h
xi: {deg: 24.0}            # caster angle [rad]; paper: xi
r: 0.141                   # wheel radius [m]; paper: r
J_s: 0.05                  # steering assembly inertia about its axis (not in the paper's Table 1) [kg m^2]; paper: J_s
I_x: 1.1                   # roll inertia of the rear frame about G (added: the point-mass M of eq. 22 is singular upright) [kg m^2]; paper: I_x
C_d: 0.15                  # aerodynamic drag coefficient, F = C_d v^2 [N s^2/m^2]; paper: C_d
F_z0: 245.0                # nominal load of the stiffness values [N]; paper: F_z0
k_lambda: 3675.0           # longitudinal slip stiffness at F_z0 [N]; paper: k_lambda
k_gamma: 2940.0            # cornering stiffness at F_z0 [N/rad]; paper: k_gamma
k_phi: 196.0               # camber stiffness at F_z0 [N/rad]; paper: k_phi
lam_sm: 0.1                # slip ratio at peak force [1]; paper: lambda_sm0
lam_smax: 0.3              # slip ratio where the tail reaches alpha F_m [1]; paper: lambda_max
alpha_s: 0.8               # tail fraction of peak, longitudinal [1]; paper: alpha_x
lam_gm: 0.10510424         # tan of peak slip angle [1]; paper: lambda_gamma_m0
lam_gmax: 0.31531272       # side-slip ratio where the tail ends [1]; paper: x_max
alpha_g: 0.9               # tail fraction of peak, lateral [1]; paper: alpha_y
coupled: 1.0               # 1: coupled model (62)-(63); 0: independent (30)-(31) [1]
a_1: -1.6666666666666667   # coupling, eq. (62) [1]; paper: a_1
a_2: -2.0                  # coupling, eq. (63) [1]; paper: a_2
a_3: 10.0                  # coupling, eq. (63) [1]; paper: a_3
sigma_g: 0.1               # lateral relaxation length [m]; paper: sigma_gamma
v_reg: 0.3                 # slip regularisation speed (low-speed blend) [m/s]; paper: v_reg
tau_lt: 0.03               # time constant of the load-transfer acceleration [s]; paper: tau_lt
steer_max: {deg: 30.0}     # steer angle limit [rad]; paper: phi_max
steer_rate_max: 3.0        # steering servo rate limit [rad/s]
tau_steer: 0.02            # steering servo rate time constant [s]
steer_dynamic: 0.0         # 1: full steering dynamics (16) with M_s (13) driven by a servo torque; 0: kinematic (17) [1]
K_servo_p: 150.0           # servo torque per steer-angle error (angle reference = integrated rate command) [N m/rad]
K_servo: 15.0              # servo torque per steer-rate error [N m s/rad]
tau_s_max: 4.0             # servo torque limit [N m]
tau_wheel: 0.05            # wheel-speed loop time constant [s]
wheel_acc_max: 300.0       # wheel spin acceleration limit (torque limit over wheel inertia) [rad/s^2]
omega_max: 200.0           # wheel-speed command limit [rad/s]
dt: 0.001                  # fixed integration step (RK4) [s]
roll_limit: {deg: 60.0}    # |roll| beyond which the bike has fallen [rad]
imu_x: 0.3                 # IMU position forward of C2 [m]
imu_z: 0.3                 # IMU height above C2 in the rear frame [m]
front_passive: true        # front wheel passive: no brake, no motor; it rolls freely and any front command is ignored (the Rutgers pocket bike: rear-wheel drive) [true/false]
# Operating envelope (moto_control.envelope): the limits a reference may ask for. Computed
# from the values above; the two that no other value gives, with their basis:
_envelope:
  # top speed: stock 49 cc pocket bikes do 35-45 km/h with a 25 kg rider-less frame; with
  # the ~22 kg of computer and batteries and a hub motor, 8 m/s (29 km/h) is the design speed
  v_max: 8.0               # top speed of the set [m/s]
  # footpegs about 0.15 m above the ground and 0.21 m out from the centre plane: they touch
  # at atan(0.15 / 0.21) = 35.5 deg of lean
  lean_clearance: {deg: 35.0}  # lean at which a part touches the ground [rad]
