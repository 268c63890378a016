# A long run that iterates quickly (coarse 1D grid, unreachable tolerance): every topic of the
# loop is published every few tenths of a second, for the live monitoring and Foxglove tests
# (tests/test_bag_e2e.py), which stop it long before it ends. (long_run.yaml's fine grid makes
# each outer iteration last ~4.5 s on an idle machine, 8.2 s of 1D in two: a tool waiting for
# the network's convergence message waited that long, and longer on a busy core.)
description: long-running, fast-iterating baseline for the live monitoring tests
network: default
condition: complete
cam:
  enabled: true
oned:
  enabled: true
  tolerance: 1.0e-15
  dx_max_mm: 5.0
outer:
  max_iterations: 1000
inversion:
  enabled: true
