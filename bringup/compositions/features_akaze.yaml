# The AKAZE extractor (486-bit "akaze486" MLDB descriptors) in ORB's place: an override of features.yaml's
# block for either composition, used like features_brisk.yaml (which says why it extends nothing).
features:
  extractor: {component: akaze_extractor, params: {features: 1000, threshold: 0.001, octaves: 4,
                                                    sublevels: 4}}
