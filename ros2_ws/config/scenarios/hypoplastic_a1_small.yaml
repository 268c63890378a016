# Hypoplastic right A1 (diameter 0.7 mm < 0.8 mm, Krabbe-Hartkamp 1998) instead of an absent
# one: the right ACA territory is fed mostly from the left ICA through the ACoA.
description: right A1 hypoplastic (0.7 mm), CAM on
network: default
condition: hypoplastic_A1
ipsilateral: R
variant:
  - hypoplastic: RA1
heart:
  mode: model                # closed-loop heart-pulmonary circulation (Eq 3-4, App. A)
  period_s: 1.0
cam:
  enabled: true
oned:
  enabled: true
inversion:
  enabled: true
