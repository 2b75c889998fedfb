# Microsoft 7-Scenes with the BRISK extractor (512-bit "brisk512" descriptors) in ORB's place; the rest of
# the composition is 7scenes.yaml's.
extends: [7scenes.yaml, ../compositions/features_brisk.yaml]
