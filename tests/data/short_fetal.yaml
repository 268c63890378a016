# A short full run for the recording tools' tests: fetal-type PCA (so the CAM iterates),
# prescribed heart, 1D on, inversion on.
description: fetal-type PCA, prescribed heart, for bag tool tests
network: default
condition: fetal_PCA
variant:
  - remove: RP1
  - scale_radius: {segment: RPCoA, factor: 1.4}
heart: {mode: prescribed}
cam: {enabled: true}
oned: {enabled: true}
inversion: {enabled: true}
