# Synthetic RGB-D sequences with the BRISK extractor (512-bit "brisk512" descriptors) in ORB's place; the
# rest of the composition is synthetic_rgbd.yaml's.
extends: [synthetic_rgbd.yaml, ../compositions/features_brisk.yaml]
