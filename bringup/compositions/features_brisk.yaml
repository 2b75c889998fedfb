# The BRISK extractor (512-bit "brisk512" descriptors) in ORB's place: an override of features.yaml's block,
# not a composition. A camera config lists it after the config it changes, e.g.
#   extends: [7scenes.yaml, ../compositions/features_brisk.yaml]
# and the same file serves either composition (7scenes_brisk.yaml, 7scenes_rtabmap_brisk.yaml). It extends
# nothing: a base listed later overrides earlier ones, so it must not bring features.yaml's defaults back over
# the camera config's own overrides.
features:
  extractor: {component: brisk_extractor, params: {features: 1000, threshold: 30, octaves: 3}}
