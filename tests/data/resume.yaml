# Two conditions (the baseline anatomy for the CAM set-points, then a fetal-type PCA), twelve
# outer iterations each that cannot converge (unreachable 1D tolerance) on a coarse 1D grid:
# long enough to be killed in the middle and resumed (tests/test_resume_e2e.py).
description: resume test - interrupted and continued runs
network: default
condition: fetal_PCA
variant:
  - remove: RP1
  - scale_radius: {segment: RPCoA, factor: 1.4}
heart:
  mode: model
oned:
  enabled: true
  tolerance: 1.0e-15
  dx_max_mm: 5.0
outer:
  max_iterations: 12
inversion:
  enabled: true
