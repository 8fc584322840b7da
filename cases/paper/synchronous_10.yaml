# Paper case: synchronous deployment at 10 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: synchronous_10
mode: synchronous
airspeed: 10.0
drive:
  axis1: {law: constant, torque: 14.0}
  axis2: {law: constant, torque: 14.0}
