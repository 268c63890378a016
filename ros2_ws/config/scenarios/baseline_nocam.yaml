# Baseline without autoregulation: every outlet a fixed bed R_sa,0 + R_v (Table A2).
# Fig 3). At baseline the CAM sits at its set-point (Q = Q_0), so this run also defines the
description: complete CoW, no stenosis, CAM off
network: default
condition: complete
heart:
  mode: model                # closed-loop heart-pulmonary circulation (Eq 3-4, App. A)
  period_s: 1.0
cam:
  enabled: false
oned:
  enabled: true
inversion:
  enabled: true
