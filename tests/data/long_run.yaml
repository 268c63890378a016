# A deliberately long run (fine 1D grid, unreachable tolerance) for interrupt and fault tests:
# it is stopped from outside long before it ends.
description: long-running baseline for fault-injection tests
network: default
condition: complete
cam:
  enabled: true
oned:
  enabled: true
  tolerance: 1.0e-15
  dx_max_mm: 0.25
outer:
  max_iterations: 1000
inversion:
  enabled: true              # so the inversion node runs (and can be killed) too
