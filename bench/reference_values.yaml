# Published / quoted reference values that modslam_bench shows beside its own measurements, in columns
# headed "published: <system>". They are NOT measured by modslam_bench; each names its source. An entry
# applies to the dataset folder whose name is `dataset`.
#
# Keys: ate_rmse_cm (ATE RMSE), tracking_median_ms (median tracking time per frame), ms_per_frame (time per
# frame of a frame-to-frame odometry), mapping_mean_ms (mean local-mapping time per keyframe).
references:
  - dataset: 7scenes_tsdf1000
    system: ORB-SLAM2 (RGB-D, full system)
    source: "modslam issue 3: the original ORB-SLAM2 measured on this clip on a machine of this kind"
    ate_rmse_cm: 4.7
    tracking_median_ms: 18.4
  - dataset: 7scenes_tsdf1000
    system: OpenCV RgbdOdometry (issue 3)
    source: "modslam issue 3: cv::rgbd::RgbdOdometry chained frame to frame on this clip, as quoted there"
    ate_rmse_cm: 7.5
    ms_per_frame: 21
  # TUM RGB-D sequences under their download folder names.
  - dataset: rgbd_dataset_freiburg1_desk
    system: ORB-SLAM2 (RGB-D, paper)
    source: "Mur-Artal and Tardos, ORB-SLAM2, IEEE T-RO 2017, Table III (ATE RMSE, median of 5 runs)"
    ate_rmse_cm: 1.6
  - dataset: rgbd_dataset_freiburg1_desk2
    system: ORB-SLAM2 (RGB-D, paper)
    source: "Mur-Artal and Tardos, ORB-SLAM2, IEEE T-RO 2017, Table III (ATE RMSE, median of 5 runs)"
    ate_rmse_cm: 2.2
  - dataset: rgbd_dataset_freiburg1_room
    system: ORB-SLAM2 (RGB-D, paper)
    source: "Mur-Artal and Tardos, ORB-SLAM2, IEEE T-RO 2017, Table III (ATE RMSE, median of 5 runs)"
    ate_rmse_cm: 4.7
  - dataset: rgbd_dataset_freiburg2_desk
    system: ORB-SLAM2 (RGB-D, paper)
    source: "Mur-Artal and Tardos, ORB-SLAM2, IEEE T-RO 2017, Table III (ATE RMSE, median of 5 runs)"
    ate_rmse_cm: 0.9
  - dataset: rgbd_dataset_freiburg2_xyz
    system: ORB-SLAM2 (RGB-D, paper)
    source: "Mur-Artal and Tardos, ORB-SLAM2, IEEE T-RO 2017, Table III (ATE RMSE, median of 5 runs)"
    ate_rmse_cm: 0.4
  - dataset: rgbd_dataset_freiburg3_long_office_household
    system: ORB-SLAM2 (RGB-D, paper)
    source: "Mur-Artal and Tardos, ORB-SLAM2, IEEE T-RO 2017, Table III (ATE RMSE, median of 5 runs)"
    ate_rmse_cm: 1.0
  - dataset: rgbd_dataset_freiburg3_nostructure_texture_near_withloop
    system: ORB-SLAM2 (RGB-D, paper)
    source: "Mur-Artal and Tardos, ORB-SLAM2, IEEE T-RO 2017, Table III (ATE RMSE, median of 5 runs)"
    ate_rmse_cm: 1.9
