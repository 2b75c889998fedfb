# Synthetic RGB-D sequences rendered by modslam_synth (calibration.yaml travels with the sequence).
extends: ../compositions/orbslam2.yaml
camera: {calibration: dataset}
