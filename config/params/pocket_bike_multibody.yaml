# Pocket-bike variant of the 11-DoF multibody plant: the Nehaoua 2013 / Sharp 2004
# geometry of nehaoua_2013.yaml scaled to the ~50 kg riderless pocket bike of pocket_bike.yaml
# (the Lagrangian set: 0.95 m wheelbase, 0.141 m wheels, CoG 0.45 m ahead of the rear contact
# and 0.35 m high, 24 deg castor, 0.06 m trail). No multibody parameter set of such a bike is
# known to this project: every value below is a scaled or re-estimated ESTIMATE; measure and
# replace them for a real bike. Same keys, units and axes as nehaoua_2013.yaml. Keys starting
# with "_" are ignored by the loader; "_sim" holds the matching inner loops and IMU mount for
# moto_dynamics.multibody.sim_plant.MultibodySimConfig (used by test/test_pocket_multibody.py).
# Each key's comment: its meaning [unit]; paper: its symbol in Nehaoua et al. (2013).
name: pocket_bike_multibody
sources:
  scaling_law: >-
    Froude (gravity-consistent) scaling of the nehaoua_2013 set: length scale L = 0.95 / 1.365
    = 0.696 for the frame, fork and suspension points; time scale sqrt(L) (g is the same);
    each body's mass re-estimated (masses below) and, with a mass ratio r_m = m_new / m_old,
    inertias I_new = I_old r_m L^2, spring rates k_new = k_old r_F / L and preloads
    F0_new = F0_old r_F (r_F = new / old static load carried: the same static travel as a
    fraction of the size, lambda_new = L lambda_old), dampers c_new = c_old r_F / sqrt(L)
    (the same damping ratio: c / (2 sqrt(k m)) is unchanged when k ~ r_F / L, m ~ r_F).
  geometry: >-
    Table 1 points (x_Gr ... z_Su, l_PB) times L, except: wheel radii rho_f = rho_r = 0.141 m
    (90/65-6.5 tyre, pocket_bike.yaml r), not L * 0.31 m: the pocket bike's wheels are
    relatively smaller. h_p = rho_r - z_Rr so that the rear wheel centre sits rho_r above the
    ground at zero travel, as in nehaoua_2013. x_Rf, z_Rf and l_PB were then solved (Newton,
    on moto_dynamics.multibody.model.kinematics at zero travel) for three conditions: front wheel
    centre rho_f above the ground, wheelbase 0.9500 m, and trail 0.060 m (pocket_bike.yaml
    l_t; 0.94 of the L-scaled 0.0924 m trail of nehaoua_2013, i.e. about the same
    trail/wheelbase 0.063 against 0.068; with the L-scaled fork offset the small wheel alone
    would cut the trail to 0.035 m). The resulting fork offset is 2.5 mm (small wheel,
    24 deg castor). Castor eps unchanged (-0.4189 rad = 24.0 deg = pocket_bike.yaml xi).
  centre_of_mass: >-
    x_Gr, z_Gr re-estimated: the L-scaled rear-body CoM gives a total CoG 0.479 m ahead of the
    rear contact and 0.253 m high; the rear body was moved (+0.137 m up, -0.029 m back) so
    that the total CoG is at pocket_bike.yaml's b = 0.45 m and h = 0.35 m (battery, computer
    and servo on the frame), so the two pocket-bike plants are the same bike. Static split
    (eq. 60): 232.3 N front (47.4 %), 258.1 N rear.
  masses: >-
    Total 50.0 kg (pocket_bike.yaml m: 25-28 kg stock minibike + ~22 kg equipment), no rider.
    Per body (estimates): front wheel with tyre and brake 3.0 kg (pocket_bike.yaml J_s note),
    rear wheel with hub motor/sprocket 5.0 kg, lower fork (legs, axle, calliper) 1.0 kg,
    upper front (handlebar, clamps, stanchions) 3.0 kg, swing arm 2.0 kg, rear body (frame,
    engine/battery, computer, IMU) 36.0 kg. The rear-body share drops from 76 % (165.13 of
    216.97 kg, with rider) to 72 %: no rider, relatively heavier wheels.
  inertias: >-
    Rear body, upper front and swing arm: I_old r_m L^2 (r_m = 36/165.13, 3/9.99, 2/8). The
    rear body keeps the with-rider distribution (incl. I_xz > 0) scaled: an estimate; it gives
    a roll radius of gyration of 0.18 m about G_r (pocket_bike.yaml: 0.15 m about the total
    CoG). Wheels: I_old r_m (0.141 / rho_old)^2 (scaled with the wheel, not the frame):
    polar 0.049 (rear) and 0.023 (front) kg m^2.
  suspension: >-
    r_F from the sprung static loads (axle load less the unsprung weight; rear unsprung: wheel
    + x_Gs/x_Rr = 0.643 of the swing arm): front 193.0 / 897.7 N = 0.2150, rear 196.4 / 847.6
    N = 0.2317. k_f = 17000 r_F / L, F0_f = 906.3 r_F, c_f = 1000 r_F / sqrt(L); the same for
    the wheel-referred rear (58570 N/m, 1946.22 N, 4000 N s/m). Preload and sag are those of
    nehaoua_2013 in proportion (both forks sit within a few mm of zero travel at rest).
  steering_damper: >-
    C_delta = 6.944 r_m L^1.5 (units N m s = M L^2 / T; r_m = 7/29.14 of the front assembly)
    = 0.97 N m s/rad. Estimate.
  tyres_vertical: >-
    k_z = k_old r_Fz / L (r_Fz = axle load ratio 0.2140 front, 0.2476 rear): 40 and 50 kN/m
    against 130/140 kN/m. The small, low-pressure 90/65-6.5 tyres are much softer; this also
    equals the same radial deflection as a share of the section height (58.5 mm against 84
    and 99 mm): 5.8 and 5.2 mm at rest. Radial damping c_z = 800 r_Fz / sqrt(L).
  tyres_transient: >-
    Relaxation lengths scaled with the tyre size (0.141 / 0.31 = 0.45): 0.045 m longitudinal,
    0.09 m lateral (nehaoua_2013: 0.1 / 0.2 m, Pacejka ch. 7). Estimates. v_low, friction,
    omega_brake, dt as nehaoua_2013.
  tyres: >-
    MF-MC coefficients of nehaoua_2013 (120/70 ZR17 front, 180/55 ZR17 rear of [20]) kept:
    the formula is normalised by Fz0, so the normalised shape (K_alpha/Fz, K_gamma/Fz, peak
    friction) is that of the sports tyres. Fz0 scaled to the static loads of this bike
    (232.3 N front, 258.1 N rear). Crown radius R0 = 0.045 m: half the 90 mm section width
    (the [20] crown radii, 0.060 and 0.095 m, are about half their tyre widths). Known
    limitation: small 90/65-6.5 minibike tyres are softer than sports tyres per unit load
    (pocket_bike.yaml estimates 12 /rad cornering and 15 longitudinal against 16.7 / 13.4
    /rad and 25.9 here); no MF fit of such a tyre was found, so the sports-tyre shape is kept.
  sim: >-
    _sim.actuators: the inner loops of moto_dynamics.multibody.actuators re-tuned by the
    rules of ActuatorParams' docstring for this bike's inertias (see _sim.notes);
    _sim.imu_x / imu_z: IMU 0.3 m ahead of the rear axle line and 0.3 m above the ground at
    rest (pocket_bike.yaml imu_x, imu_z).
x_Gr: 0.0604               # rear body CoM from P, x [m]; paper: x_Gr
z_Gr: 0.2144               # rear body CoM from P, z [m]; paper: z_Gr
x_Gf: 0.03146              # upper front body CoM from B, x [m]; paper: x_Gf
z_Gf: 0.08609              # upper front body CoM from B, z [m]; paper: z_Gf
x_Gl: 0.04726              # lower front body CoM from B, x [m]; paper: x_Gl
z_Gl: -0.183               # lower front body CoM from B, z [m]; paper: z_Gl
x_Gs: -0.2457              # swing arm CoM from P, x [m]; paper: x_Gs
z_Gs: -0.03445             # swing arm CoM from P, z [m]; paper: z_Gs
x_Rr: -0.3821              # rear wheel centre from P, x [m]; paper: x_Rr
z_Rr: -0.0444              # rear wheel centre from P, z [m]; paper: z_Rr
x_Rf: 0.00254              # front wheel centre from B, x [m]; paper: x_Rf
z_Rf: -0.2716              # front wheel centre from B, z [m]; paper: z_Rf
x_Sl: -0.07287             # rear shock lower mount from P (swing arm), x [m]; paper: x_Sl
z_Sl: -0.1271              # rear shock lower mount from P (swing arm), z [m]; paper: z_Sl
x_Su: -0.04315             # rear shock upper mount from P (rear body), x [m]; paper: x_Su
z_Su: 0.08908              # rear shock upper mount from P (rear body), z [m]; paper: z_Su
l_PB: 0.4982               # P to steering-head point B (Table 1 "l_PR") [m]; paper: l_PB
h_p: 0.1854                # height of P at z = 0 (Table 1 "h_n") [m]; paper: h_p
rho_f: 0.141               # front wheel radius [m]; paper: rho_f
rho_r: 0.141               # rear wheel radius [m]; paper: rho_r
m_Gr: 36.0                 # mass, rear body, with the rider where there is one [kg]; paper: m_Gr
m_Gf: 3.0                  # mass, upper front body [kg]; paper: m_Gf
m_Gl: 1.0                  # mass, lower front body [kg]; paper: m_Gl
m_Gs: 2.0                  # mass, swing arm [kg]; paper: m_Gs
m_Rr: 5.0                  # mass, rear wheel [kg]; paper: m_Rr
m_Rf: 3.0                  # mass, front wheel [kg]; paper: m_Rf
k_f: 5252.0                # front fork spring along the steer axis [N/m]; paper: k_f
F0_f: 194.9                # front spring force at lambda_f = 0 (preload) [N]; paper: F0_f
c_f: 257.7                 # front fork damping (estimate) [N s/m]; paper: c_f
k_r: 19500.0               # rear suspension rate, wheel-referred [N/m]; paper: k_r
F0_r: 451.0                # rear preload, wheel-referred [N]; paper: F0_r
c_r: 1111.0                # rear damping, wheel-referred (estimate) [N s/m]; paper: c_r
k_zf: 39970.0              # front tyre radial stiffness [N/m]; paper: k_zf
k_zr: 49810.0              # rear tyre radial stiffness [N/m]; paper: k_zr
c_zf: 205.2                # front tyre radial damping [N s/m]; paper: c_zf
c_zr: 237.4                # rear tyre radial damping [N s/m]; paper: c_zr
C_delta: 0.9685            # steering damper [N m s/rad]; paper: C_delta
sigma_xf: 0.045            # front longitudinal relaxation length [m]; paper: sigma_xf
sigma_xr: 0.045            # rear longitudinal relaxation length [m]; paper: sigma_xr
sigma_yf: 0.09             # front lateral relaxation length [m]; paper: sigma_yf
sigma_yr: 0.09             # rear lateral relaxation length [m]; paper: sigma_yr
I_Gr_xx: 1.171             # inertia, rear body [kg m^2]; paper: I_Gr,xx
I_Gr_yy: 2.325             # inertia, rear body [kg m^2]; paper: I_Gr,yy
I_Gr_zz: 1.582             # inertia, rear body [kg m^2]; paper: I_Gr,zz
I_Gr_xz: 0.3898            # rear body product of inertia (ISO) [kg m^2]; paper: I_Gr,xz
I_Gf_xx: 0.1951            # inertia, upper front body [kg m^2]; paper: I_Gf,xx
I_Gf_yy: 0.2304            # inertia, upper front body [kg m^2]; paper: I_Gf,yy
I_Gf_zz: 0.06              # inertia, upper front body about the steer axis [kg m^2]; paper: I_Gf,zz
I_Gs_xx: 0.002422          # inertia, swing arm [kg m^2]; paper: I_Gs,xx
I_Gs_yy: 0.03136           # inertia, swing arm [kg m^2]; paper: I_Gs,yy
I_Gs_zz: 0.03136           # inertia, swing arm [kg m^2]; paper: I_Gs,zz
I_Rr_xx: 0.02936           # inertia, rear wheel diametral [kg m^2]; paper: I_Rr,xx
I_Rr_yy: 0.04891           # inertia, rear wheel polar [kg m^2]; paper: I_Rr,yy
I_Rf_xx: 0.01289           # inertia, front wheel diametral [kg m^2]; paper: I_Rf,xx
I_Rf_yy: 0.02311           # inertia, front wheel polar [kg m^2]; paper: I_Rf,yy

eps: -0.4189               # castor rotation about j_phi (ISO: negative) [rad]; paper: epsilon
v_low: 0.5                 # speed floor of the slip denominators [m/s]; paper: v_low
friction: 1.0              # 1: Magic Formula forces on; 0: frictionless ground [1]
omega_brake: 1.0           # relative spin at which the brake torque reaches its full value (tanh) [rad/s]; paper: omega_b
dt: 0.001                  # fixed integration step (RK4) [s]
front_tyre:
  Fz0: 232.3               # nominal load of the coefficients [N]
  R0: 0.045                # crown radius of the tyre section (lever of the aligning moment) [m]
  pDx1: 1.381              # longitudinal friction coefficient at Fz0 [1]
  pDx2: -0.04143           # variation of the longitudinal friction with load (per dfz) [1]
  pEx1: 0.0263             # longitudinal curvature factor at Fz0 [1]
  pEx2: 0.27056            # variation of the longitudinal curvature with load [1]
  pEx3: -0.0769            # variation of the longitudinal curvature with load squared [1]
  pEx4: 1.1268             # longitudinal curvature asymmetry, driving against braking [1]
  pKx1: 25.94              # longitudinal slip stiffness per unit load at Fz0 [1]
  pKx2: -4.233             # variation of the longitudinal slip stiffness per unit load with load [1]
  pKx3: 0.3369             # exponential variation of the longitudinal slip stiffness with load [1]
  Cx: 1.6064               # longitudinal shape factor [1]
  rBx1: 13.476             # stiffness factor of the weighting of F_x by the slip angle [1/rad]
  rBx2: 11.354             # variation of that stiffness factor with the longitudinal slip [1]
  Cxal: 1.1231             # shape factor of the weighting of F_x by the slip angle [1]
  pKy1: 22.841             # maximum cornering stiffness per unit nominal load [1/rad]
  pKy2: 2.1578             # shape of the cornering stiffness over the load [1]
  pKy3: 2.5058             # load of the cornering stiffness knee, per Fz0 [1]
  pKy4: -0.08088           # variation of the knee load with camber squared [1/rad^2]
  pKy5: -0.22882           # reduction of the cornering stiffness with camber squared [1/rad^2]
  pKy6: 0.69677            # camber stiffness per unit load at Fz0 [1/rad]
  pKy7: -0.03077           # variation of the camber stiffness per unit load with load [1/rad]
  pDy1: 1.3                # lateral friction coefficient at Fz0 [1]
  pDy2: 0.0                # exponential variation of the lateral friction with load [1]
  pDy3: 0.0                # reduction of the lateral friction with camber squared [1/rad^2]
  pEy1: -1.2556            # lateral curvature factor [1]
  pEy2: -3.2068            # variation of the lateral curvature with camber squared [1/rad^2]
  pEy4: -3.998             # variation of the lateral curvature with camber (sign of the slip angle) [1/rad]
  Cy: 0.8327               # lateral shape factor [1]
  Cga: 0.86765             # shape factor of the camber force [1]
  Ega: -15.815             # curvature factor of the camber force [1]
  rBy1: 7.7856             # stiffness factor of the weighting of F_y by the longitudinal slip [1]
  rBy2: 8.1697             # variation of that stiffness factor with the slip angle [1/rad]
  rBy3: -0.05914           # slip-angle shift of that stiffness factor [rad]
  Cyka: 1.0533             # shape factor of the weighting of F_y by the longitudinal slip [1]
  qBz1: 10.486             # stiffness factor of the pneumatic trail at Fz0 [1/rad]
  qBz2: -0.001154          # variation of the trail stiffness factor with load [1/rad]
  qBz5: -0.68973           # variation of the trail stiffness factor with |camber| [1/rad]
  qBz6: 1.0411             # variation of the trail stiffness factor with camber squared [1/rad^2]
  qBz9: 27.445             # stiffness factor of the residual aligning torque [1/rad]
  qBz10: -1.0792           # share of the lateral stiffness factor B_y C_y in the residual torque [1]
  qDz1: 0.19796            # peak pneumatic trail per crown radius at Fz0 [1]
  qDz2: 0.06563            # variation of the peak trail with load [1]
  qDz3: 0.2199             # variation of the peak trail with |camber| [1/rad]
  qDz4: 0.21866            # variation of the peak trail with camber squared [1/rad^2]
  qDz8: 0.3682             # residual aligning torque per camber, per load and crown radius [1/rad]
  qDz9: 0.1218             # variation of the residual torque per camber with load [1/rad]
  qDz10: 0.25439           # residual aligning torque per camber times |camber| [1/rad^2]
  qDz11: -0.17873          # variation of that residual torque with load [1/rad^2]
  qEz1: -0.91586           # curvature factor of the pneumatic trail [1]
  qEz2: 0.11625            # variation of the trail curvature with load [1]
  qEz5: 1.4387             # variation of the trail curvature with camber [1/rad]
  qHz3: -0.003789          # slip-angle shift of the residual torque per camber [1]
  qHz4: -0.01557           # variation of that shift with load [1]
  Ct: 1.0917               # shape factor of the pneumatic trail [1]
rear_tyre:
  Fz0: 258.1               # nominal load of the coefficients [N]
  R0: 0.045                # crown radius of the tyre section (lever of the aligning moment) [m]
  pDx1: 1.355              # longitudinal friction coefficient at Fz0 [1]
  pDx2: -0.0603            # variation of the longitudinal friction with load (per dfz) [1]
  pEx1: 0.0263             # longitudinal curvature factor at Fz0 [1]
  pEx2: 0.27056            # variation of the longitudinal curvature with load [1]
  pEx3: -0.0769            # variation of the longitudinal curvature with load squared [1]
  pEx4: 1.1268             # longitudinal curvature asymmetry, driving against braking [1]
  pKx1: 25.94              # longitudinal slip stiffness per unit load at Fz0 [1]
  pKx2: -4.233             # variation of the longitudinal slip stiffness per unit load with load [1]
  pKx3: 0.3369             # exponential variation of the longitudinal slip stiffness with load [1]
  Cx: 1.6064               # longitudinal shape factor [1]
  rBx1: 13.476             # stiffness factor of the weighting of F_x by the slip angle [1/rad]
  rBx2: 11.354             # variation of that stiffness factor with the longitudinal slip [1]
  Cxal: 1.1231             # shape factor of the weighting of F_x by the slip angle [1]
  pKy1: 15.791             # maximum cornering stiffness per unit nominal load [1/rad]
  pKy2: 1.6935             # shape of the cornering stiffness over the load [1]
  pKy3: 1.4604             # load of the cornering stiffness knee, per Fz0 [1]
  pKy4: 0.669              # variation of the knee load with camber squared [1/rad^2]
  pKy5: 0.18708            # reduction of the cornering stiffness with camber squared [1/rad^2]
  pKy6: 0.45512            # camber stiffness per unit load at Fz0 [1/rad]
  pKy7: 0.013293           # variation of the camber stiffness per unit load with load [1/rad]
  pDy1: 1.3                # lateral friction coefficient at Fz0 [1]
  pDy2: 0.0                # exponential variation of the lateral friction with load [1]
  pDy3: 0.0                # reduction of the lateral friction with camber squared [1/rad^2]
  pEy1: -2.2227            # lateral curvature factor [1]
  pEy2: -1.669             # variation of the lateral curvature with camber squared [1/rad^2]
  pEy4: -4.288             # variation of the lateral curvature with camber (sign of the slip angle) [1/rad]
  Cy: 0.9                  # lateral shape factor [1]
  Cga: 0.61397             # shape factor of the camber force [1]
  Ega: -19.99              # curvature factor of the camber force [1]
  rBy1: 7.7856             # stiffness factor of the weighting of F_y by the longitudinal slip [1]
  rBy2: 8.1697             # variation of that stiffness factor with the slip angle [1/rad]
  rBy3: -0.05914           # slip-angle shift of that stiffness factor [rad]
  Cyka: 1.0533             # shape factor of the weighting of F_y by the longitudinal slip [1]
  qBz1: 10.041             # stiffness factor of the pneumatic trail at Fz0 [1/rad]
  qBz2: 0.0                # variation of the trail stiffness factor with load [1/rad]
  qBz5: -0.76784           # variation of the trail stiffness factor with |camber| [1/rad]
  qBz6: 0.73422            # variation of the trail stiffness factor with camber squared [1/rad^2]
  qBz9: 16.39              # stiffness factor of the residual aligning torque [1/rad]
  qBz10: -0.35549          # share of the lateral stiffness factor B_y C_y in the residual torque [1]
  qDz1: 0.26331            # peak pneumatic trail per crown radius at Fz0 [1]
  qDz2: 0.030987           # variation of the peak trail with load [1]
  qDz3: -0.62013           # variation of the peak trail with |camber| [1/rad]
  qDz4: 0.98524            # variation of the peak trail with camber squared [1/rad^2]
  qDz8: 0.50453            # residual aligning torque per camber, per load and crown radius [1/rad]
  qDz9: 0.36312            # variation of the residual torque per camber with load [1/rad]
  qDz10: -0.19168          # residual aligning torque per camber times |camber| [1/rad^2]
  qDz11: -0.40709          # variation of that residual torque with load [1/rad^2]
  qEz1: -0.19924           # curvature factor of the pneumatic trail [1]
  qEz2: -0.017638          # variation of the trail curvature with load [1]
  qEz5: 3.6511             # variation of the trail curvature with camber [1/rad]
  qHz3: -0.028448          # slip-angle shift of the residual torque per camber [1]
  qHz4: -0.009862          # variation of that shift with load [1]
  Ct: 1.3153               # shape factor of the pneumatic trail [1]
_sim:
  notes: >-
    Inner loops re-tuned with the rules of moto_dynamics.multibody.actuators.ActuatorParams
    for this bike. The full-size defaults are sized for the 0.763 kg m^2 steer and 0.64 kg m^2
    rear-wheel inertias: here steer_kd dt / J = 0.96 on M[delta, delta] = 0.078 kg m^2 at
    trim (0.1 on the full-size bike, near the discrete limit), and in the 5 m/s straight run of
    test/test_pocket_multibody.py they held only 4.72 m/s after 3 s (these: 5.00 m/s).
    Steering: kp = J (51 rad/s)^2 = 203 -> 200 N m/rad, kd = 2 sqrt(kp J) = 7.9 -> 7.5 N m
    s/rad (about critical, kd dt / J = 0.096), torque limit 4 N m, 30 deg stop and 3 rad/s
    (pocket_bike.yaml: hobby-grade servo). Wheels: kp dt / J_wheel = 0.47 as the full-size
    loop: 23 N m s/rad rear (J 0.049), integral time 50 ms (ki 460 N m/rad); front brake
    11 N m s/rad (J 0.023). Limits: drive 30 N m (hub motor; 0.4 g), rear brake 30 N m,
    front brake 60 N m (about 0.9 g), wheel-speed command 200 rad/s (pocket_bike.yaml
    omega_max). Estimates. front_passive: true, as pocket_bike.yaml: the Rutgers pocket bike
    (Yi and Zhang 2012, Fig. 1, Sec. 2) is rear-wheel driven, its inputs are the steering and the
    rear-wheel speed; the front brake gains above are then unused.
  actuators:
    dt: 0.001              # loop period (the plant step; zero-order hold) [s]
    steer_kp: 200.0        # servo torque per steer-angle error [N m/rad]
    steer_kd: 7.5          # servo torque per steer-rate error [N m s/rad]
    steer_torque_max: 4.0  # servo torque limit [N m]
    steer_max: {deg: 30.0}  # limit of the steer reference [rad]
    steer_rate_max: 3.0    # steer-rate command limit [rad/s]
    wheel_kp: 23.0         # rear loop torque per wheel-speed error [N m s/rad]
    wheel_ki: 460.0        # rear loop integral gain [N m/rad]
    drive_torque_max: 30.0  # drive torque limit (rear) [N m]
    rear_brake_max: 30.0   # rear brake torque limit [N m]
    front_brake_kp: 11.0   # front brake torque per overspeed [N m s/rad]
    front_brake_max: 60.0  # front brake torque limit [N m]
    omega_max: 200.0       # wheel-speed command limit [rad/s]
    front_passive: true    # no front brake: the front wheel rolls freely [true/false]
  imu_x: -0.0821            # IMU point from the swing-arm pivot P, rear body frame, x forward [m]
  imu_z: 0.1146             # IMU point from P, rear body frame, z up [m]
