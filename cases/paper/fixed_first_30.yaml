# Paper case: fixed-first deployment at 30 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: fixed_first_30
mode: fixed-first
airspeed: 30.0
drive:
  axis1: {law: constant, torque: 24.0}
  axis2: {law: constant, torque: 15.0}
