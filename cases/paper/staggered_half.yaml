# The staggered mode on the paper's wing at 40 m/s (not a case of the paper): axis 2 starts when
# axis 1 has done half of its travel, with the paper's nonfixed-first torques of Table 3.
base: paper_wing.yaml
name: staggered_half_40
mode: staggered
stagger_fraction: 0.5
airspeed: 40.0
drive:
  axis1: {law: constant, torque: 15.0}
  axis2: {law: constant, torque: 8.0}
