# ORB-SLAM2-style composition: tracking, mapping and loop-closing groups.
# Tracking's extractor, depth / stereo association, matcher and pose optimiser are the `features` section of
# features.yaml, shared with rtabmap.yaml. Camera configs in bringup/config/ extend this file and add their
# `camera` section.
composition: orbslam2
extends: features.yaml

tracking:
  motion: {component: constant_velocity}
  relocalizer: {component: pnp_relocalizer}
  landmarks: {component: depth_landmark_creator, params: {close_depth_baselines: 40, min_new: 100}}
  keyframes: {component: orbslam_keyframe_policy, params: {max_frames: 30}}
  settings:
    input_queue: 4
    input_overflow: drop_oldest   # live cameras: tracking always works on the freshest frame
    keyframe_queue: 16            # keyframes are never dropped (block)

# One thread, in priority order per keyframe: insert, cull recent landmarks, triangulate; then, while no
# keyframe waits: fuse, local BA (interrupted by the next keyframe), cull redundant keyframes.
mapping:
  store: {component: keyframe_map_store, params: {min_covisibility_weight: 15}}
  landmark_culling: {component: recent_landmark_culler, params: {min_found_ratio: 0.25, min_observations: 2}}
  triangulation_matcher: {component: epipolar_matcher}
  triangulator: {component: landmark_triangulator}
  fuser: {component: projection_fuser}
  bundle_adjuster: {component: ceres_local_bundle_adjuster}
  keyframe_culling: {component: redundant_keyframe_culler, params: {redundancy: 0.9}}
  settings:
    triangulation_neighbours: 10
    fusion_neighbours: 10
    fusion_second_neighbours: 5
    local_window_keyframes: 15    # the new keyframe and its 15 strongest covisible ones are adjusted
    thread_priority: idle         # SCHED_IDLE: tracking gets the CPU first when cores are short

# One thread, per keyframe mapping has finished: visual words, database lookup, loop hypotheses; for a
# consistent hypothesis: geometric verification, loop fusion and the essential graph, sent to mapping as one
# correction batch; once it is in the map, a bundle adjustment of the whole map, sent the same way. The incremental vocabulary needs no file; to use a trained one instead:
#   vocabulary: {component: dbow2_vocabulary, params: {file: /path/to/ORBvoc.txt}}
loop_closing:
  vocabulary: {component: incremental_vocabulary}
  database: {component: inverted_index_keyframe_store}   # DS: written here, versions read by relocalisation
  database_query: {component: inverted_index_lookup}    # C3: loop detection's and relocalisation's lookups
  detector: {component: covisibility_consistent_loop_detector, params: {min_consistency: 3}}
  verifier: {component: rigid_loop_verifier}
  fuser: {component: projection_fuser}
  graph_optimizer: {component: ceres_essential_graph_optimizer, params: {min_covisibility_weight: 100}}
  global_bundle_adjuster: {component: ceres_local_bundle_adjuster, params: {first_iterations: 10,
                                                                           second_iterations: 10}}
  settings:
    min_map_keyframes: 10
    min_keyframes_between_loops: 10
    thread_priority: idle
