# Microsoft 7-Scenes with the BRISK extractor (512-bit "brisk512" descriptors) in ORB's place; the rest of
# the composition is 7scenes.yaml's.
extends: 7scenes.yaml
tracking:
  extractor: {component: brisk_extractor, params: {features: 1000, threshold: 30, octaves: 3}}
