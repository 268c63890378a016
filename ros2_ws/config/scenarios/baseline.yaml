# Baseline: complete Circle of Willis, no stenosis, cerebral autoregulation on (Section 3.1,
# Fig 3). At baseline the CAM sits at its set-point (Q = Q_0), so this run also defines the
# set-points Q_0 of every variant run.
description: complete CoW, no stenosis, CAM on
network: default
condition: complete
heart:
  mode: model                # closed-loop heart-pulmonary circulation (Eq 3-4, App. A)
  period_s: 1.0
cam:
  enabled: true
oned:
  enabled: true
inversion:
  enabled: true
