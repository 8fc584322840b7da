# Paper case: nonfixed-first deployment at 10 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: nonfixed_first_10
mode: nonfixed-first
airspeed: 10.0
drive:
  axis1: {law: constant, torque: 26.0}
  axis2: {law: constant, torque: 20.0}
