# Synthetic RGB-D sequences with the BRISK extractor (512-bit "brisk512" descriptors) in ORB's place; the
# rest of the composition is synthetic_rgbd.yaml's.
extends: synthetic_rgbd.yaml
tracking:
  extractor: {component: brisk_extractor, params: {features: 1000, threshold: 30, octaves: 3}}
