# Missing right A1 segment of the ACA (Section 3.2, Fig 5): the right ACA territory is fed from
# the left ICA through the ACoA. "Absent" rather than hypoplastic so that the ipsilateral A1 flow
# is exactly the measured 0 % (Zarrinkoob 0 ± 0); hypoplastic_a1_small.yaml keeps a 0.7 mm A1.
description: right A1 absent, CAM on
network: default
condition: hypoplastic_A1
ipsilateral: R
variant:
  - remove: RA1
heart:
  mode: model                # closed-loop heart-pulmonary circulation (Eq 3-4, App. A)
  period_s: 1.0
cam:
  enabled: true
oned:
  enabled: true
inversion:
  enabled: true
