# The paper's whole study: 3 deployment modes x 5 airspeeds (Table 3), as one sweep.
base: paper_wing.yaml
name: paper
sweep:
  mode: [synchronous, nonfixed-first, fixed-first]
  airspeed: [10.0, 20.0, 30.0, 40.0, 50.0]
