# The controller's Lagrangian design model of the Nehaoua et al. (2013) multibody bike
# (nehaoua_2013.yaml):
# a moto_dynamics.params.LagrangianParams set whose mass and geometry match the multibody plant,
# for EIC runs on model:=multibody (config/scenarios/figure8_multibody.yaml). SI units; angles
# in rad or as {deg: x}. This is not a plant of its own: it is what the controller believes.
# Each key's comment: its meaning [unit]; paper: its symbol in Yi and Zhang (2012).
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
    Kept from table1_racing (Yi and Zhang (2012), Table 1): its load-normalised stiffnesses are close to the
    Magic Formula set of nehaoua_2013 at F_z0 (longitudinal 25.9 /1 against pKx1 = 25.94;
    cornering 15.0 /rad against 16.7 front and 13.4 rear; camber 0.77 /rad against 0.70 and
    0.46). Peak slips, tails, coupling, relaxation and the actuator limits are table1_racing's.
  imu: >-
    imu_x = imu_z = 0.5 m: moto_dynamics.multibody.sim_plant mounts the multibody IMU 0.5 m ahead of
    C2 and 0.5 m above the ground at rest.
m: 216.97                  # mass of the bike (the paper: rear frame with wheels, the model's one body) [kg]; paper: m
b: 0.696                   # horizontal distance C2 -> G [m]; paper: b
l: 1.365                   # wheelbase C1C2 [m]; paper: l
l_t: 0.085                 # mechanical trail [m]; paper: l_t
h: 0.460                   # height of G [m]; paper: h
xi: {deg: 23.37}           # caster angle [rad]; paper: xi
r: 0.297                   # wheel radius [m]; paper: r
J_s: 0.763                 # steering assembly inertia about its axis (not in the paper's Table 1) [kg m^2]; paper: J_s
I_x: 14.9                  # roll inertia of the rear frame about G (added: the point-mass M of eq. 22 is singular upright) [kg m^2]; paper: I_x
C_d: 0.0                   # aerodynamic drag coefficient, F = C_d v^2 [N s^2/m^2]; paper: C_d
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
  # as table1_racing: this Lagrangian design model has no aerodynamic lift, weave/wobble modes
  # or tyre heating, so it is not a model of the bike beyond about 25 m/s (90 km/h); the
  # multibody plant it stands for has its wobble at 8-10 Hz and its weave turning stable only
  # above 8.1 m/s (docs/stability.md). Without this, the drive and tyres give 59 m/s.
  v_max: 25.0              # top speed of the set [m/s]
