# The paper's folding wing: Wang et al., "Deployment Modes and Aerodynamic Analysis of UAV
# Orthogonal Biaxial Folding Wing", Aerospace 2023, 10(1), 26.
# Table 1 gives the wing mass and centroidal inertia, Table 2 the air. Everything the paper
# does not give is an assumption, chosen as in docs/paper-model.md section 6 and
# listed under `assumptions` (each one names the field it sets).
# The 15 case files of this folder extend this one (`base: paper_wing.yaml`).
schema_version: 1
name: paper
description: Orthogonal biaxial folding wing of Wang et al. (2023), Tables 1-2.
mode: synchronous
airspeed: 10.0
air:
  density: 1.205        # kg/m^3, Table 2
  viscosity: 2.593e-5   # Pa*s, Table 2
wing:
  mass: 1.56            # kg, Table 1
  inertia:              # Table 1, centroidal, wing CAD axes (x chord to LE, y thickness, z span)
    unit: kg*mm^2
    frame: wing
    xx: 2.6362e5
    yy: 2.6824e5
    zz: 5.051e3
  cg: [0.742, 0.0, -0.04]
  planform:
    span: 1.423
    root_chord: 0.25
    tip_chord: 0.25
    thickness: 0.05
    root_le: [0.0625, 0.0, 0.03]
plate:
  mass: 0.3
  inertia: {unit: kg*m^2, frame: plate, xx: 5.0e-4, yy: 5.0e-4, zz: 5.0e-4}
  cg: [0.0, 0.0, -0.03]
joints:
  axis1: {axis: [0.0, 0.0, 1.0], point: [0.0, 0.0, 0.0], stowed_deg: 0.0, deployed_deg: 90.0}
  axis2: {axis: [0.0, 1.0, 0.0], point: [0.0, 0.0, 0.0], stowed_deg: 0.0, deployed_deg: 90.0}
drive:
  axis1: {law: constant, torque: 14.0}
  axis2: {law: constant, torque: 14.0}
time:
  dt: 0.002             # s, the paper's Fluent time step
  t_max: 1.0            # s, the paper's deployment time limit
backend:
  kind: panel
assumptions:
  wing.planform.span: "1.423 m = sqrt(12) k_s of a uniform bar, k_s = 0.411 m the span radius of gyration from Table 1; the paper gives no span"
  wing.planform.root_chord: "0.25 m: the flow domain is 20 m = 80 chords (section 2.3); a solid ~21 % thick section reconciles Table 1's Izz"
  wing.planform.thickness: "0.05 m (t/c = 0.2) from the thickness radius of gyration of Table 1"
  wing.planform.root_le: "root gap e1 = 0.03 m between axis 1 and the wing root; axis 2 at the quarter chord (LE 0.0625 m above it when stowed)"
  wing.cg: "H1 = span/2 + e1 = 0.742 m along the span; CG 0.04 m (0.16 c) aft of axis 2 (section at 0.41 c)"
  plate: "not given in the paper: 0.3 kg, CG 0.03 m from axis 2, 5e-4 kg*m^2 (negligible next to the wing except in I_B)"
  joints: "axes intersect (P1 = P2); latches at 90 deg, stops at 0 deg"
  drive: "each case file carries the paper's Table 3 minimum torques for its mode and airspeed"
