# The baseline with each 1D segment driven by its two 0D nodes (oned.mode segments, the paper's
# coupling; the default is the coupled network) at Δx ≤ 2 mm, without the inversion: the
# per-segment mode over ROS 2 against in process, and its 0D cycle's mass balance at every
# sample (tests/test_run_e2e.py).
description: baseline, 1D segments driven by their 0D nodes, Δx ≤ 2 mm
network: default
condition: complete
oned:
  mode: segments
  dx_max_mm: 2.0
inversion:
  enabled: false
