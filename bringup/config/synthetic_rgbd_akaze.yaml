# Synthetic RGB-D sequences with the AKAZE extractor (486-bit "akaze486" MLDB descriptors) in ORB's place;
# the rest of the composition is synthetic_rgbd.yaml's.
extends: [synthetic_rgbd.yaml, ../compositions/features_akaze.yaml]
