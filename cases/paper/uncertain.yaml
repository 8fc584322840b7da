# The paper's study under what the paper does not give: the hinge offsets, the chord, the
# plate's mass and inertia (our assumed values: paper_wing.yaml `assumptions`). Each sample is
# the whole study at three airspeeds (common samples for the three modes), its minimum torque
# found per mode (`foldwing uncertainty --metric rays`) and the run at that torque stored.
#   foldwing uncertainty cases/paper/uncertain.yaml --out uncertain.h5 --workers 2
# Ranges: H1 (wing CG along the span from axis 1, 0.742 m assumed) +-10 %; the wing CG's offset
# from axis 2 along the chord (0.04 m assumed: the part of H2 the paper leaves open) 0.01-0.07
# m; the chord over the 0.197-0.25 m the paper's figures allow (root and tip together, the
# wing stays rectangular); plate mass and inertia log-normal about the assumed 0.3 kg and
# 5e-4 kg*m^2 (a factor ~1.5 and ~2 at one sigma), bounded. The stall angle of the panel
# model is not a spec field and stays at its default (12 deg).
base: paper_wing.yaml
name: paper
sweep:
  mode: [synchronous, nonfixed-first, fixed-first]
  airspeed: [10.0, 30.0, 50.0]
uncertain:
  method: sobol
  samples: 16           # base samples N: N (d + 2) = 112 per case, 1008 in all
  seed: 2023
  inputs:
    wing.cg.0: {dist: uniform, low: 0.668, high: 0.816}
    wing.cg.2: {dist: uniform, low: -0.07, high: -0.01}
    wing.planform.root_chord: {dist: uniform, low: 0.197, high: 0.25,
                               also: [wing.planform.tip_chord]}
    plate.mass: {dist: lognormal, median: 0.3, sigma: 0.4, low: 0.1, high: 1.0}
    plate.inertia.xx: {dist: lognormal, median: 5.0e-4, sigma: 0.7, low: 1.0e-4,
                       high: 5.0e-3, also: [plate.inertia.yy, plate.inertia.zz]}
