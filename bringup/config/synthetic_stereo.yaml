# Synthetic rectified stereo sequences rendered by modslam_synth --stereo.
extends: ../compositions/orbslam2.yaml
camera: {calibration: dataset}
