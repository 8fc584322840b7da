# Paper case: synchronous deployment at 20 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: synchronous_20
mode: synchronous
airspeed: 20.0
drive:
  axis1: {law: constant, torque: 10.0}
  axis2: {law: constant, torque: 8.0}
