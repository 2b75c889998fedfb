# Synthetic RGB-D sequences with the AKAZE extractor (486-bit "akaze486" MLDB descriptors) in ORB's place;
# the rest of the composition is synthetic_rgbd.yaml's.
extends: synthetic_rgbd.yaml
tracking:
  extractor: {component: akaze_extractor, params: {features: 1000, threshold: 0.001, octaves: 4, sublevels: 4}}
