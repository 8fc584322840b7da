# Paper case: synchronous deployment at 30 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: synchronous_30
mode: synchronous
airspeed: 30.0
drive:
  axis1: {law: constant, torque: 12.0}
  axis2: {law: constant, torque: 2.0}
