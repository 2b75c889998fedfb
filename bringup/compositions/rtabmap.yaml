# RTAB-Map-style composition (the thesis's modular RTAB-Map): odometry at frame rate; at the detection rate a
# memory iteration per location: rehearsal, working memory, Bayes-filter loop detection, retrieval from and
# transfer to an SQLite long-term memory, loop verification and a pose graph.
# Odometry's extractor, depth / stereo association, matcher and pose optimiser are the `features` section of
# features.yaml, the block the ORB-SLAM2 composition (orbslam2.yaml) reads too. Camera configs in
# bringup/config/ extend this file and add their `camera` section.
composition: rtabmap
extends: features.yaml

odometry:
  # RTAB-Map's F2M: a local feature map of the last keyframes, tracked with the features.matcher and
  # features.pose slots.
  estimator: {component: frame_to_map_odometry}
  settings:
    input_queue: 4
    input_overflow: drop_oldest   # live cameras: odometry always works on the freshest frame
    location_queue: 8             # locations are never dropped (block)
    detection_rate: 1.0           # locations per second of sensor time (Rtabmap/DetectionRate)

# One thread, one iteration per location.
memory:
  vocabulary: {component: incremental_vocabulary}        # RTAB-Map's dictionary, grown from the locations
  rehearsal: {component: similarity_rehearsal}           # merge into the previous location above 0.6
  working_memory: {component: working_memory_store}      # DS: RAM
  long_term_memory: {component: sqlite_long_term_memory} # DS: modslam_run puts it in OUT/long_term_memory.db
  database: {component: inverted_index_keyframe_store}  # DS: working memory's bags by word (ORB-SLAM2's database)
  database_query: {component: inverted_index_lookup}     # C3: the locations sharing words (ORB-SLAM2's lookup)
  loop_detector: {component: bayes_loop_detector}        # C6: Bayes filter, loop threshold 0.11
  memory_manager: {component: rtabmap_memory_manager}    # DM: retrieval and transfer
  verifier: {component: rigid_loop_verifier}             # C6 with transform: ORB-SLAM2's loop verifier
  graph_optimizer: {component: ceres_pose_graph_optimizer}
  settings:
    thread_priority: normal
