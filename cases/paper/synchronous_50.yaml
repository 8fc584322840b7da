# Paper case: synchronous deployment at 50 m/s with the paper's Table 3 torques.
# The paper: synchronous deployment cannot complete at 50 m/s (no Table 3 entry);
# this case carries the 40 m/s torques to show it.
base: paper_wing.yaml
name: synchronous_50
mode: synchronous
airspeed: 50.0
drive:
  axis1: {law: constant, torque: 18.0}
  axis2: {law: constant, torque: 2.0}
