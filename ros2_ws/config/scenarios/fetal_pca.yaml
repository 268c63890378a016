# Fetal-type posterior cerebral artery on the right (Section 3.2, Fig 4): the right P1 is absent
# and the right PCA territory is fed by the right ICA through the PCoA, which in a fetal-type
# configuration is as wide as a P1 (radius x1.4: 0.73 -> 1.02 mm; Hoksbergen 2003: PCoA diameter
# correlates negatively with P1 diameter). The CAM set-points come from the baseline anatomy,
# run first within the same run.
description: fetal-type PCA (right P1 absent, large right PCoA), CAM on
network: default
condition: fetal_PCA
ipsilateral: R
variant:
  - remove: RP1
  - scale_radius: {segment: RPCoA, factor: 1.4}
heart:
  mode: model                # closed-loop heart-pulmonary circulation (Eq 3-4, App. A)
  period_s: 1.0
cam:
  enabled: true
oned:
  enabled: true
inversion:
  enabled: true
