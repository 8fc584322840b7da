# Paper case: nonfixed-first deployment at 40 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: nonfixed_first_40
mode: nonfixed-first
airspeed: 40.0
drive:
  axis1: {law: constant, torque: 15.0}
  axis2: {law: constant, torque: 8.0}
