# Paper case: synchronous deployment at 40 m/s with the paper's Table 3 torques.
base: paper_wing.yaml
name: synchronous_40
mode: synchronous
airspeed: 40.0
drive:
  axis1: {law: constant, torque: 18.0}
  axis2: {law: constant, torque: 2.0}
