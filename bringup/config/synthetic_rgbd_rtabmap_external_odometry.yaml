# The RTAB-Map-style composition on synthetic RGB-D with an external odometry instead of visual odometry:
# the sequence's odometry.txt, which modslam_synth simulates as a drifting wheel odometry (0.5 % scale error,
# half a degree of heading per metre). Loop closure and the pose graph must remove that drift; the features
# still make the locations the Bayes filter compares.
extends: synthetic_rgbd_rtabmap.yaml
odometry:
  estimator: {component: external_odometry}
