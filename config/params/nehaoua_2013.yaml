# Nehaoua, Arioui, Seguy and Mammar (2013): the 11-DoF, six-body motorcycle.
# SI units, ISO axes (x forward, y left, z up); angles in rad or as {deg: x}. Every scalar key is
# a field of moto_dynamics.multibody.params.MultibodyParams; front_tyre / rear_tyre hold the
# MF-MC coefficients (moto_dynamics.multibody.magic_formula.MF_NAMES). Unknown keys are an error.
# Each key's comment: its meaning [unit]; paper: its symbol in Nehaoua et al. (2013).
name: nehaoua_2013
sources:
  table1: >-
    Nehaoua et al. (2013), Table 1 (geometry). "h_n" is read as h_p of eq. (15) and "l_PR" as l_PB of eq. (20):
    with these the rear and front wheel centres sit exactly rho_r and rho_f above the ground at
    zero travel (0.3608 - 0.0638 = 0.297; 0.6386 - 0.3146 = 0.324), wheelbase 1.365 m.
  table2: "Nehaoua et al. (2013), Table 2 (masses)"
  table3: >-
    Nehaoua et al. (2013), Table 3. I_Gf = diag(1.341, 1.584, 0.4125) in the
    steering frame R_delta: the smallest value about the steer axis, as for a handlebar/fork
    top; diag satisfies the triangle inequality (1.341 + 0.4125 > 1.584). I_Gr,xz = +3.691 in
    ISO: TUMFTM/motorcycle_model Data/Group_Frame.xml (same 2004 set, z up) has a positive
    x-z product for the frame (2.267 without rider), i.e. principal axis pitched nose-down.
  table4: >-
    Table 4 is missing from the paper. Values from Sharp, Evangelou and Limebeer (2004), ref.
    [20], as published in TUMFTM/motorcycle_model (Motorcycle.mbsx: steering_damper 6.944,
    F0_suspension_f 906.30 N, F0_suspension_r 1946.22 N; Data/Group_*_wheel.xml: c_z 130000
    and 141000 N/m): front 17 kN/m, rear 58.6 kN/m, tyre 130/140
    kN/m. Sourced estimates. The rear rate and preload are read as wheel-referred: along
    Table 1's shock (lever arm 0.079 m about P against 0.549 m to the axle) 58.6 kN/m would let
    the swing arm sag about 1 rad under the static load.
  estimates: >-
    Not in the paper or the sources found: fork damping c_f 1000 N s/m, rear damping c_r 4000
    N s/m (wheel-referred; about 0.3 of critical on the unsprung mass), tyre radial damping 800
    N s/m (TUMFTM d_z), relaxation lengths 0.1 m (longitudinal) and 0.2 m (lateral) (Pacejka,
    Tyre and Vehicle Dynamics, ch. 7: 0.1-0.3 m), v_low 0.5 m/s, omega_brake 1 rad/s.
  tyres: >-
    MF-MC coefficients of the 120/70 ZR17 front and 180/55 ZR17 rear (Evangelou's fit in [20]),
    copied from TUMFTM/motorcycle_model Data/Group_Front_wheel.xml and Group_Rear_wheel.xml
    (commit 2bf23171), crown radii R0 = rc_FW 0.060 m and rc_RW 0.095 m from the same files.
    Fz0 = 1100 N (front) and 1600 N (rear) are the nominal loads of [20] (TUMFTM
    writes its static loads 1139.58 / 1305.17 N there). The formula is MBSim's
    MagicFormulaSharp. Values are in the published (native) convention, pKy1 and pKy6 > 0;
    moto_dynamics.multibody.magic_formula maps them to ISO (appendix 8; docs/errata.md). At Fz0:
    K_alpha/Fz = 16.68 (front), 13.42 (rear) /rad; K_gamma/Fz = 0.697, 0.455 /rad.
x_Gr: 0.1289               # rear body CoM from P, x [m]; paper: x_Gr
z_Gr: 0.1116               # rear body CoM from P, z [m]; paper: z_Gr
x_Gf: 0.0452               # upper front body CoM from B, x [m]; paper: x_Gf
z_Gf: 0.1237               # upper front body CoM from B, z [m]; paper: z_Gf
x_Gl: 0.0679               # lower front body CoM from B, x [m]; paper: x_Gl
z_Gl: -0.263               # lower front body CoM from B, z [m]; paper: z_Gl
x_Gs: -0.353               # swing arm CoM from P, x [m]; paper: x_Gs
z_Gs: -0.0495              # swing arm CoM from P, z [m]; paper: z_Gs
x_Rr: -0.549               # rear wheel centre from P, x [m]; paper: x_Rr
z_Rr: -0.0638              # rear wheel centre from P, z [m]; paper: z_Rr
x_Rf: 0.0474               # front wheel centre from B, x [m]; paper: x_Rf
z_Rf: -0.3655              # front wheel centre from B, z [m]; paper: z_Rf
x_Sl: -0.1047              # rear shock lower mount from P (swing arm), x [m]; paper: x_Sl
z_Sl: -0.1826              # rear shock lower mount from P (swing arm), z [m]; paper: z_Sl
x_Su: -0.062               # rear shock upper mount from P (rear body), x [m]; paper: x_Su
z_Su: 0.128                # rear shock upper mount from P (rear body), z [m]; paper: z_Su
h_p: 0.3608                # height of P at z = 0 (Table 1 "h_n") [m]; paper: h_p
l_PB: 0.6831               # P to steering-head point B (Table 1 "l_PR") [m]; paper: l_PB
rho_f: 0.324               # front wheel radius [m]; paper: rho_f
rho_r: 0.297               # rear wheel radius [m]; paper: rho_r
eps: -0.4189               # castor rotation about j_phi (ISO: negative) [rad]; paper: epsilon
m_Gr: 165.13               # mass, rear body, with the rider where there is one [kg]; paper: m_Gr
m_Gf: 9.99                 # mass, upper front body [kg]; paper: m_Gf
m_Gl: 7.25                 # mass, lower front body [kg]; paper: m_Gl
m_Gs: 8.0                  # mass, swing arm [kg]; paper: m_Gs
m_Rr: 14.7                 # mass, rear wheel [kg]; paper: m_Rr
m_Rf: 11.9                 # mass, front wheel [kg]; paper: m_Rf
I_Gr_xx: 11.085            # inertia, rear body [kg m^2]; paper: I_Gr,xx
I_Gr_yy: 22.013            # inertia, rear body [kg m^2]; paper: I_Gr,yy
I_Gr_zz: 14.982            # inertia, rear body [kg m^2]; paper: I_Gr,zz
I_Gr_xz: 3.691             # rear body product of inertia (ISO) [kg m^2]; paper: I_Gr,xz
I_Gf_xx: 1.341             # inertia, upper front body [kg m^2]; paper: I_Gf,xx
I_Gf_yy: 1.584             # inertia, upper front body [kg m^2]; paper: I_Gf,yy
I_Gf_zz: 0.4125            # inertia, upper front body about the steer axis [kg m^2]; paper: I_Gf,zz
I_Gs_xx: 0.02              # inertia, swing arm [kg m^2]; paper: I_Gs,xx
I_Gs_yy: 0.259             # inertia, swing arm [kg m^2]; paper: I_Gs,yy
I_Gs_zz: 0.259             # inertia, swing arm [kg m^2]; paper: I_Gs,zz
I_Rr_xx: 0.383             # inertia, rear wheel diametral [kg m^2]; paper: I_Rr,xx
I_Rr_yy: 0.638             # inertia, rear wheel polar [kg m^2]; paper: I_Rr,yy
I_Rf_xx: 0.27              # inertia, front wheel diametral [kg m^2]; paper: I_Rf,xx
I_Rf_yy: 0.484             # inertia, front wheel polar [kg m^2]; paper: I_Rf,yy
C_delta: 6.944             # steering damper [N m s/rad]; paper: C_delta
k_f: 17000.0               # front fork spring along the steer axis [N/m]; paper: k_f
F0_f: 906.3                # front spring force at lambda_f = 0 (preload) [N]; paper: F0_f
c_f: 1000.0                # front fork damping (estimate) [N s/m]; paper: c_f
k_r: 58570.0               # rear suspension rate, wheel-referred [N/m]; paper: k_r
F0_r: 1946.22              # rear preload, wheel-referred [N]; paper: F0_r
c_r: 4000.0                # rear damping, wheel-referred (estimate) [N s/m]; paper: c_r
k_zf: 130000.0             # front tyre radial stiffness [N/m]; paper: k_zf
k_zr: 140000.0             # rear tyre radial stiffness [N/m]; paper: k_zr
c_zf: 800.0                # front tyre radial damping [N s/m]; paper: c_zf
c_zr: 800.0                # rear tyre radial damping [N s/m]; paper: c_zr
sigma_xf: 0.1              # front longitudinal relaxation length [m]; paper: sigma_xf
sigma_xr: 0.1              # rear longitudinal relaxation length [m]; paper: sigma_xr
sigma_yf: 0.2              # front lateral relaxation length [m]; paper: sigma_yf
sigma_yr: 0.2              # rear lateral relaxation length [m]; paper: sigma_yr
v_low: 0.5                 # speed floor of the slip denominators [m/s]; paper: v_low
friction: 1.0              # 1: Magic Formula forces on; 0: frictionless ground [1]
omega_brake: 1.0           # relative spin at which the brake torque reaches its full value (tanh) [rad/s]; paper: omega_b
dt: 0.001                  # fixed integration step (RK4) [s]
front_tyre:
  Fz0: 1100.0              # nominal load of the coefficients [N]
  R0: 0.060                # crown radius of the tyre section (lever of the aligning moment) [m]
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
  Fz0: 1600.0              # nominal load of the coefficients [N]
  R0: 0.095                # crown radius of the tyre section (lever of the aligning moment) [m]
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
