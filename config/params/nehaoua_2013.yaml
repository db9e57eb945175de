# Seed 000 (Nehaoua, Arioui, Seguy, Mammar 2013): the 11-DoF, six-body motorcycle.
# SI units, ISO axes (x forward, y left, z up); angles in rad or as {deg: x}. Every scalar key is
# a field of moto_dynamics.multibody.params.MultibodyParams; front_tyre / rear_tyre hold the
# MF-MC coefficients (moto_dynamics.multibody.magic_formula.MF_NAMES). Unknown keys are an error.
name: nehaoua_2013
sources:
  table1: >-
    seed 000 Table 1 (geometry). "h_n" is read as h_p of eq. (15) and "l_PR" as l_PB of eq. (20):
    with these the rear and front wheel centres sit exactly rho_r and rho_f above the ground at
    zero travel (0.3608 - 0.0638 = 0.297; 0.6386 - 0.3146 = 0.324), wheelbase 1.365 m.
  table2: "seed 000 Table 2 (masses), as read in shared/seed-notes.md"
  table3: >-
    seed 000 Table 3 as read in shared/seed-notes.md. I_Gf = diag(1.341, 1.584, 0.4125) in the
    steering frame R_delta: the smallest value about the steer axis, as for a handlebar/fork
    top; diag satisfies the triangle inequality (1.341 + 0.4125 > 1.584). I_Gr,xz = +3.691 in
    ISO: TUMFTM/motorcycle_model Data/Group_Frame.xml (same 2004 set, z up) has a positive
    x-z product for the frame (2.267 without rider), i.e. principal axis pitched nose-down.
  table4: >-
    Table 4 is missing from the seed. Values from Sharp, Evangelou and Limebeer (2004), ref.
    [20], as published in TUMFTM/motorcycle_model (Motorcycle.mbsx: steering_damper 6.944,
    F0_suspension_f 906.30 N, F0_suspension_r 1946.22 N; Data/Group_*_wheel.xml: c_z 130000
    and 141000 N/m) and shared/seed-notes.md (front 17 kN/m, rear 58.6 kN/m, tyre 130/140
    kN/m). Sourced estimates. The rear rate and preload are read as wheel-referred: along
    Table 1's shock (lever arm 0.079 m about P against 0.549 m to the axle) 58.6 kN/m would let
    the swing arm sag about 1 rad under the static load.
  estimates: >-
    Not in the seed or the sources found: fork damping c_f 1000 N s/m, rear damping c_r 4000
    N s/m (wheel-referred; about 0.3 of critical on the unsprung mass), tyre radial damping 800
    N s/m (TUMFTM d_z), relaxation lengths 0.1 m (longitudinal) and 0.2 m (lateral) (Pacejka,
    Tyre and Vehicle Dynamics, ch. 7: 0.1-0.3 m), v_low 0.5 m/s, omega_brake 1 rad/s.
  tyres: >-
    MF-MC coefficients of the 120/70 ZR17 front and 180/55 ZR17 rear (Evangelou's fit in [20]),
    copied from TUMFTM/motorcycle_model Data/Group_Front_wheel.xml and Group_Rear_wheel.xml
    (commit 2bf23171), crown radii R0 = rc_FW 0.060 m and rc_RW 0.095 m from the same files.
    Fz0 = 1100 N (front) and 1600 N (rear) are the nominal loads of [20] (shared/seed-notes.md;
    TUMFTM writes its static loads 1139.58 / 1305.17 N there). The formula is MBSim's
    MagicFormulaSharp. Values are in the published (native) convention, pKy1 and pKy6 > 0;
    moto_dynamics.multibody.magic_formula maps them to ISO (appendix 8; docs/errata.md). At Fz0:
    K_alpha/Fz = 16.68 (front), 13.42 (rear) /rad; K_gamma/Fz = 0.697, 0.455 /rad.
x_Gr: 0.1289
z_Gr: 0.1116
x_Gf: 0.0452
z_Gf: 0.1237
x_Gl: 0.0679
z_Gl: -0.263
x_Gs: -0.353
z_Gs: -0.0495
x_Rr: -0.549
z_Rr: -0.0638
x_Rf: 0.0474
z_Rf: -0.3655
x_Sl: -0.1047
z_Sl: -0.1826
x_Su: -0.062
z_Su: 0.128
h_p: 0.3608
l_PB: 0.6831
rho_f: 0.324
rho_r: 0.297
eps: -0.4189
m_Gr: 165.13
m_Gf: 9.99
m_Gl: 7.25
m_Gs: 8.0
m_Rr: 14.7
m_Rf: 11.9
I_Gr_xx: 11.085
I_Gr_yy: 22.013
I_Gr_zz: 14.982
I_Gr_xz: 3.691
I_Gf_xx: 1.341
I_Gf_yy: 1.584
I_Gf_zz: 0.4125
I_Gs_xx: 0.02
I_Gs_yy: 0.259
I_Gs_zz: 0.259
I_Rr_xx: 0.383
I_Rr_yy: 0.638
I_Rf_xx: 0.27
I_Rf_yy: 0.484
C_delta: 6.944
k_f: 17000.0
F0_f: 906.3
c_f: 1000.0
k_r: 58570.0
F0_r: 1946.22
c_r: 4000.0
k_zf: 130000.0
k_zr: 140000.0
c_zf: 800.0
c_zr: 800.0
sigma_xf: 0.1
sigma_xr: 0.1
sigma_yf: 0.2
sigma_yr: 0.2
v_low: 0.5
friction: 1.0
omega_brake: 1.0
dt: 0.001
front_tyre:
  Fz0: 1100.0
  R0: 0.060
  pDx1: 1.381
  pDx2: -0.04143
  pEx1: 0.0263
  pEx2: 0.27056
  pEx3: -0.0769
  pEx4: 1.1268
  pKx1: 25.94
  pKx2: -4.233
  pKx3: 0.3369
  Cx: 1.6064
  rBx1: 13.476
  rBx2: 11.354
  Cxal: 1.1231
  pKy1: 22.841
  pKy2: 2.1578
  pKy3: 2.5058
  pKy4: -0.08088
  pKy5: -0.22882
  pKy6: 0.69677
  pKy7: -0.03077
  pDy1: 1.3
  pDy2: 0.0
  pDy3: 0.0
  pEy1: -1.2556
  pEy2: -3.2068
  pEy4: -3.998
  Cy: 0.8327
  Cga: 0.86765
  Ega: -15.815
  rBy1: 7.7856
  rBy2: 8.1697
  rBy3: -0.05914
  Cyka: 1.0533
  qBz1: 10.486
  qBz2: -0.001154
  qBz5: -0.68973
  qBz6: 1.0411
  qBz9: 27.445
  qBz10: -1.0792
  qDz1: 0.19796
  qDz2: 0.06563
  qDz3: 0.2199
  qDz4: 0.21866
  qDz8: 0.3682
  qDz9: 0.1218
  qDz10: 0.25439
  qDz11: -0.17873
  qEz1: -0.91586
  qEz2: 0.11625
  qEz5: 1.4387
  qHz3: -0.003789
  qHz4: -0.01557
  Ct: 1.0917
rear_tyre:
  Fz0: 1600.0
  R0: 0.095
  pDx1: 1.355
  pDx2: -0.0603
  pEx1: 0.0263
  pEx2: 0.27056
  pEx3: -0.0769
  pEx4: 1.1268
  pKx1: 25.94
  pKx2: -4.233
  pKx3: 0.3369
  Cx: 1.6064
  rBx1: 13.476
  rBx2: 11.354
  Cxal: 1.1231
  pKy1: 15.791
  pKy2: 1.6935
  pKy3: 1.4604
  pKy4: 0.669
  pKy5: 0.18708
  pKy6: 0.45512
  pKy7: 0.013293
  pDy1: 1.3
  pDy2: 0.0
  pDy3: 0.0
  pEy1: -2.2227
  pEy2: -1.669
  pEy4: -4.288
  Cy: 0.9
  Cga: 0.61397
  Ega: -19.99
  rBy1: 7.7856
  rBy2: 8.1697
  rBy3: -0.05914
  Cyka: 1.0533
  qBz1: 10.041
  qBz2: 0.0
  qBz5: -0.76784
  qBz6: 0.73422
  qBz9: 16.39
  qBz10: -0.35549
  qDz1: 0.26331
  qDz2: 0.030987
  qDz3: -0.62013
  qDz4: 0.98524
  qDz8: 0.50453
  qDz9: 0.36312
  qDz10: -0.19168
  qDz11: -0.40709
  qEz1: -0.19924
  qEz2: -0.017638
  qEz5: 3.6511
  qHz3: -0.028448
  qHz4: -0.009862
  Ct: 1.3153
