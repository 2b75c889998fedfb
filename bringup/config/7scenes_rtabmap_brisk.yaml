# Microsoft 7-Scenes with the RTAB-Map-style composition and the BRISK extractor in ORB's place: the same
# override as 7scenes_brisk.yaml's; the rest of the composition is 7scenes_rtabmap.yaml's.
extends: [7scenes_rtabmap.yaml, ../compositions/features_brisk.yaml]
