# Yi and Zhang (2012), Table 1: the 274 kg racing motorcycle used for paper reproduction.
# SI units; angles in rad or as {deg: x}. Every key is a field of
# moto_dynamics.params.LagrangianParams (unknown keys are an error). Each key's comment: its
# meaning [unit]; paper: its symbol in Yi and Zhang (2012).
name: table1_racing
sources:
  table1: "Yi and Zhang (2012), Table 1 (m, b, l, l_t, h, xi, r, lambda_sm, lambda_gamma_m, mu_m, k's)"
  swapped_columns: >-
    Table 1 prints k_phi = 23968 N/rad and k_gamma = 1227 N. 23968 N/rad at 1600 N is
    15 /rad of load (a cornering stiffness) and 1227 is 0.77 /rad (a camber stiffness), and
    Sec. 5.1 uses k_y0 = 24000 N. We read k_gamma = 23968 N/rad, k_phi = 1227 N/rad.
  mu_m: >-
    "mu_m = 3" has no stated meaning; a friction coefficient of 3 is not physical. We read it
    as the post-peak range x_max = 3 x_m for both slips (the table has no other source for
    x_max), so lam_smax = 0.3 and lam_gmax = 3 tan(6 deg).
  tail: "alpha_x = 0.8, alpha_y = 0.9 from Sec. 5.1 (Table 1 gives none)"
  coupling: "a_1 = -5/3, a_2 = -2, a_3 = 10 from Sec. 5.1"
  estimates: >-
    J_s, I_x, C_d, relaxation lengths and actuator limits are not in the paper. J_s: front
    assembly about the steering axis, order of Sharp-Evangelou-Limebeer 2004 front frame.
    I_x: radius of gyration about G of 0.27 m (274.2 * 0.27^2 = 20). C_d: 0.5 rho C_D A with
    C_D A = 0.33 m^2. Relaxation: typical motorcycle tyre values (Pacejka, Tyre and Vehicle
    Dynamics, ch. 7: 0.1-0.3 m).
m: 274.2                   # mass of the bike (the paper: rear frame with wheels, the model's one body) [kg]; paper: m
b: 0.81                    # horizontal distance C2 -> G [m]; paper: b
l: 1.37                    # wheelbase C1C2 [m]; paper: l
l_t: 0.15                  # mechanical trail [m]; paper: l_t
h: 0.62                    # height of G [m]; paper: h
xi: {deg: 26.1}            # caster angle [rad]; paper: xi
r: 0.3                     # wheel radius [m]; paper: r
J_s: 0.6                   # steering assembly inertia about its axis (not in the paper's Table 1) [kg m^2]; paper: J_s
I_x: 20.0                  # roll inertia of the rear frame about G (added: the point-mass M of eq. 22 is singular upright) [kg m^2]; paper: I_x
C_d: 0.2                   # aerodynamic drag coefficient, F = C_d v^2 [N s^2/m^2]; paper: C_d
F_z0: 1600.0               # nominal load of the stiffness values [N]; paper: F_z0
k_lambda: 41504.0          # longitudinal slip stiffness at F_z0 [N]; paper: k_lambda
k_gamma: 23968.0           # cornering stiffness at F_z0 [N/rad]; paper: k_gamma
k_phi: 1227.0              # camber stiffness at F_z0 [N/rad]; paper: k_phi
lam_sm: 0.1                # slip ratio at peak force [1]; paper: lambda_sm0
lam_smax: 0.3              # slip ratio where the tail reaches alpha F_m [1]; paper: lambda_max
alpha_s: 0.8               # tail fraction of peak, longitudinal [1]; paper: alpha_x
lam_gm: 0.10510424         # tan of peak slip angle [1]; paper: lambda_gamma_m0 (= tan(6 deg))
lam_gmax: 0.31531272       # side-slip ratio where the tail ends [1]; paper: x_max (= 3 * tan(6 deg))
alpha_g: 0.9               # tail fraction of peak, lateral [1]; paper: alpha_y
coupled: 1.0               # 1: coupled model (62)-(63); 0: independent (30)-(31) [1]
a_1: -1.6666666666666667   # coupling, eq. (62) [1]; paper: a_1
a_2: -2.0                  # coupling, eq. (63) [1]; paper: a_2
a_3: 10.0                  # coupling, eq. (63) [1]; paper: a_3
sigma_g: 0.2               # lateral relaxation length [m]; paper: sigma_gamma
v_reg: 0.5                 # slip regularisation speed (low-speed blend) [m/s]; paper: v_reg
tau_lt: 0.05               # time constant of the load-transfer acceleration [s]; paper: tau_lt
steer_max: {deg: 35.0}     # steer angle limit [rad]; paper: phi_max
steer_rate_max: 3.0        # steering servo rate limit [rad/s]
tau_steer: 0.02            # steering servo rate time constant [s]
steer_dynamic: 0.0         # 1: full steering dynamics (16) with M_s (13) driven by a servo torque; 0: kinematic (17) [1]
K_servo_p: 2000.0          # servo torque per steer-angle error (angle reference = integrated rate command) [N m/rad]
K_servo: 200.0             # servo torque per steer-rate error [N m s/rad]
tau_s_max: 60.0            # servo torque limit [N m]
tau_wheel: 0.05            # wheel-speed loop time constant [s]
wheel_acc_max: 200.0       # wheel spin acceleration limit (torque limit over wheel inertia) [rad/s^2]
omega_max: 250.0           # wheel-speed command limit [rad/s]
dt: 0.001                  # fixed integration step (RK4) [s]
roll_limit: {deg: 70.0}    # |roll| beyond which the bike has fallen [rad]
imu_x: 0.5                 # IMU position forward of C2 [m]
imu_z: 0.5                 # IMU height above C2 in the rear frame [m]
front_passive: false       # front wheel passive: no brake, no motor; it rolls freely and any front command is ignored (the Rutgers pocket bike: rear-wheel drive) [true/false]
# Operating envelope (moto_control.envelope): the limits a reference may ask for. Computed
# from the values above; the one that no other value gives, with its basis:
_envelope:
  # the paper's runs stay below 15 m/s; the plant has no aerodynamic lift, weave/wobble
  # modes or tyre heating, so it is not a model of this bike beyond about 25 m/s (90 km/h)
  v_max: 25.0              # top speed of the set [m/s]
