# Resolved case spec of paper-synchronous-v40: foldwing-cosim 0.1.0
# case_id: 094260f07a67dbc0
# `foldwing validate case.yaml` prints the same case_id.
schema_version: 1
name: paper-synchronous-v40
description: Orthogonal biaxial folding wing of Wang et al. (2023), Tables 1-2.
mode: synchronous
airspeed: 40.0
gravity: 9.80665
air:
  density: 1.205
  viscosity: 2.593e-05
wing:
  mass: 1.56
  inertia:
    unit: kg*mm^2
    frame: wing
    xx: 263620.0
    yy: 268240.0
    zz: 5051.0
    xy: 0.0
    xz: 0.0
    yz: 0.0
    matrix: null
  cg:
  - 0.742
  - 0.0
  - -0.04
  planform:
    span: 1.423
    root_chord: 0.25
    tip_chord: 0.25
    thickness: 0.05
    root_le:
    - 0.0625
    - 0.0
    - 0.03
  stowed_attitude:
  - - 0.0
    - 0.0
    - 1.0
  - - 0.0
    - -1.0
    - 0.0
  - - 1.0
    - 0.0
    - 0.0
plate:
  mass: 0.3
  inertia:
    unit: kg*m^2
    frame: plate
    xx: 0.0005
    yy: 0.0005
    zz: 0.0005
    xy: 0.0
    xz: 0.0
    yz: 0.0
    matrix: null
  cg:
  - 0.0
  - 0.0
  - -0.03
joints:
  axis1:
    axis:
    - 0.0
    - 0.0
    - 1.0
    point:
    - 0.0
    - 0.0
    - 0.0
    stowed_deg: 0.0
    deployed_deg: 90.0
    latch: true
    damping: 0.0
    friction: 0.0
    friction_speed: 0.1
  axis2:
    axis:
    - 0.0
    - 1.0
    - 0.0
    point:
    - 0.0
    - 0.0
    - 0.0
    stowed_deg: 0.0
    deployed_deg: 90.0
    latch: true
    damping: 0.0
    friction: 0.0
    friction_speed: 0.1
drive:
  axis1:
    law: constant
    torque: 14.0
  axis2:
    law: constant
    torque: 14.0
time:
  dt: 0.002
  t_max: 1.0
  t_end: null
  substeps: 1
dynamics: full
backend:
  kind: panel
  n_chord: 0
  n_span: 0
  cd90: null
  added_mass: true
  separated: planform
coupling:
  scheme: explicit
  relaxation: aitken
  omega: 0.5
  rtol: 1.0e-08
  atol: 1.0e-10
  max_iterations: 50
fluent:
  release: 2023R2
  case_file: folding_wing.cas.h5
  wing_zone: wing
  plate_zone: plate
  inlet_zone: inlet
  outlet_zone: outlet
  turbulence_model: k-epsilon
  iterations_per_step: 20
  cores: 32
  licenses: 1
  throttle: 4
  partition: compute
  time_limit_hours: 24
  autosave_every: 50
  wall_zones: []
  license_name: fluent
  remesh_length_min: 0.005
  remesh_length_max: 0.5
  remesh_cell_skew_max: 0.7
  nodes: 1
  mpi: intel
  hpc_license_name: anshpc
  hpc_licenses: 0
  max_requeue: 2
assumptions:
  wing.planform.span: 1.423 m = sqrt(12) k_s of a uniform bar, k_s = 0.411 m the span
    radius of gyration from Table 1; the paper gives no span
  wing.planform.root_chord: '0.25 m: the flow domain is 20 m = 80 chords (section
    2.3); a solid ~21 % thick section reconciles Table 1''s Izz'
  wing.planform.thickness: 0.05 m (t/c = 0.2) from the thickness radius of gyration
    of Table 1
  wing.planform.root_le: root gap e1 = 0.03 m between axis 1 and the wing root; axis
    2 at the quarter chord (LE 0.0625 m above it when stowed)
  wing.cg: H1 = span/2 + e1 = 0.742 m along the span; CG 0.04 m (0.16 c) aft of axis
    2 (section at 0.41 c)
  plate: 'not given in the paper: 0.3 kg, CG 0.03 m from axis 2, 5e-4 kg*m^2 (negligible
    next to the wing except in I_B)'
  joints: axes intersect (P1 = P2); latches at 90 deg, stops at 0 deg
  drive: each case file carries the paper's Table 3 minimum torques for its mode and
    airspeed
