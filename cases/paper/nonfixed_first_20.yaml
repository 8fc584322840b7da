# Paper case: nonfixed-first deployment at 20 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: nonfixed_first_20
mode: nonfixed-first
airspeed: 20.0
drive:
  axis1: {law: constant, torque: 16.0}
  axis2: {law: constant, torque: 22.0}
