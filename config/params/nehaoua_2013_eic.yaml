# The controller's Lagrangian design model of the seed 000 multibody bike (nehaoua_2013.yaml):
# a moto_dynamics.params.LagrangianParams set whose mass and geometry match the multibody plant,
# for EIC runs on model:=multibody (config/scenarios/figure8_multibody.yaml). SI units; angles
# in rad or as {deg: x}. This is not a plant of its own: it is what the controller believes.
name: nehaoua_2013_eic
sources:
  geometry: >-
    From the multibody plant at its static trim (moto_dynamics.multibody.analysis.trim_straight
    at 0 m/s, centre_of_mass, mass_matrix): total mass m = 216.97 kg; wheelbase l = 1.365 m
    (contact to contact); b = 0.696 m (rear contact to the CoG of all six bodies, horizontal);
    h = 0.460 m (CoG height); caster xi = 23.37 deg (eps = 24.0 deg less the 0.63 deg static
    pitch); mechanical trail l_t = 0.085 m (steering axis to the ground, ahead of the front
    contact); r = 0.297 m, the rear radius rho_r (the wheel-speed commands are rear-referred; the
    front rho_f = 0.324 m spins slower, so a front command of v / r never brakes a free-rolling
    front wheel); J_s = 0.763 kg m^2 = M[delta, delta]; I_x = 14.9 kg m^2 = M[phi, phi] - m h^2.
  drag: "C_d = 0: the multibody plant has no aerodynamic drag or rolling resistance"
  tyres: >-
    Kept from table1_racing (seed 002 Table 1): its load-normalised stiffnesses are close to the
    Magic Formula set of nehaoua_2013 at F_z0 (longitudinal 25.9 /1 against pKx1 = 25.94;
    cornering 15.0 /rad against 16.7 front and 13.4 rear; camber 0.77 /rad against 0.70 and
    0.46). Peak slips, tails, coupling, relaxation and the actuator limits are table1_racing's.
  imu: >-
    imu_x = imu_z = 0.5 m: moto_dynamics.multibody.sim_plant mounts the multibody IMU 0.5 m ahead of
    C2 and 0.5 m above the ground at rest.
m: 216.97
b: 0.696
l: 1.365
l_t: 0.085
h: 0.460
xi: {deg: 23.37}
r: 0.297
J_s: 0.763
I_x: 14.9
C_d: 0.0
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
  # as table1_racing: this Lagrangian design model has no aerodynamic lift, weave/wobble modes
  # or tyre heating, so it is not a model of the bike beyond about 25 m/s (90 km/h); the
  # multibody plant it stands for has its wobble at 8-10 Hz and its weave turning stable only
  # above 8.1 m/s (docs/stability.md). Without this, the drive and tyres give 59 m/s.
  v_max: 25.0
