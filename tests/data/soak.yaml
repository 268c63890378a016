# 200 outer iterations that cannot converge (unreachable 1D tolerance) on a coarse 1D grid
# (3 cells per segment, not 10: the 1D step of every iteration, its messages and its caches,
# for a third of the CPU): the soak test of the messaging, the caches and the
# recorder (tests/test_soak_e2e.py).
description: soak - 200 outer iterations of the full coupling loop
network: default
condition: complete
heart:
  mode: model
cam:
  enabled: true
oned:
  enabled: true
  tolerance: 1.0e-15
  dx_max_mm: 5.0
  min_cells: 3
outer:
  max_iterations: 200
inversion:
  enabled: false
