# Seed 002 (Yi & Zhang 2012), Table 1: the 274 kg racing motorcycle used for paper reproduction.
# SI units; angles in rad or as {deg: x}. Every key is a field of
# moto_dynamics.params.LagrangianParams (unknown keys are an error).
name: table1_racing
sources:
  table1: "seed 002 Table 1 (m, b, l, l_t, h, xi, r, lambda_sm, lambda_gamma_m, mu_m, k's)"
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
    J_s, I_x, C_d, relaxation lengths and actuator limits are not in the seed. J_s: front
    assembly about the steering axis, order of Sharp-Evangelou-Limebeer 2004 front frame.
    I_x: radius of gyration about G of 0.27 m (274.2 * 0.27^2 = 20). C_d: 0.5 rho C_D A with
    C_D A = 0.33 m^2. Relaxation: typical motorcycle tyre values (Pacejka, Tyre and Vehicle
    Dynamics, ch. 7: 0.1-0.3 m).
m: 274.2
b: 0.81
l: 1.37
l_t: 0.15
h: 0.62
xi: {deg: 26.1}
r: 0.3
J_s: 0.6
I_x: 20.0
C_d: 0.2
F_z0: 1600.0
k_lambda: 41504.0
k_gamma: 23968.0
k_phi: 1227.0
lam_sm: 0.1
lam_smax: 0.3
alpha_s: 0.8
lam_gm: 0.10510424       # tan(6 deg)
lam_gmax: 0.31531272     # 3 * tan(6 deg)
alpha_g: 0.9
coupled: 1.0
a_1: -1.6666666666666667
a_2: -2.0
a_3: 10.0
sigma_g: 0.2
v_reg: 0.5
tau_lt: 0.05
steer_max: {deg: 35.0}
steer_rate_max: 3.0
tau_steer: 0.02
steer_dynamic: 0.0
K_servo_p: 2000.0
K_servo: 200.0
tau_s_max: 60.0
tau_wheel: 0.05
wheel_acc_max: 200.0
omega_max: 250.0
dt: 0.001
roll_limit: {deg: 70.0}
imu_x: 0.5
imu_z: 0.5
# Operating envelope (moto_control.envelope): the limits a reference may ask for. Computed
# from the values above; the one that no other value gives, with its basis:
_envelope:
  # the paper's runs stay below 15 m/s; the plant has no aerodynamic lift, weave/wobble
  # modes or tyre heating, so it is not a model of this bike beyond about 25 m/s (90 km/h)
  v_max: 25.0
