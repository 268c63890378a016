# The baseline with the 1D segments coupled as one network (oned.mode network) at Δx ≤ 2 mm,
# without the inversion: the coupled network over ROS 2 against in process (tests/test_run_e2e.py).
description: baseline, coupled 1D network, Δx ≤ 2 mm
network: default
condition: complete
oned:
  mode: network
  dx_max_mm: 2.0
inversion:
  enabled: false
