# Paper case: fixed-first deployment at 20 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: fixed_first_20
mode: fixed-first
airspeed: 20.0
drive:
  axis1: {law: constant, torque: 25.0}
  axis2: {law: constant, torque: 20.0}
