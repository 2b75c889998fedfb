#include "components/component_catalogue.hpp"

#include "components/features/akaze_extractor.hpp"
#include "components/features/brisk_extractor.hpp"
#include "components/features/orb_extractor.hpp"
#include "components/features/rgbd_depth_association.hpp"
#include "components/features/stereo_depth_association.hpp"
#include "components/loop_closing/bayes_loop_detector.hpp"
#include "components/loop_closing/essential_graph_optimizer.hpp"
#include "components/loop_closing/pose_graph_optimizer.hpp"
#include "components/loop_closing/rigid_loop_verifier.hpp"
#include "components/mapping/epipolar_matcher.hpp"
#include "components/mapping/keyframe_culler.hpp"
#include "components/mapping/landmark_culler.hpp"
#include "components/mapping/landmark_fuser.hpp"
#include "components/mapping/landmark_triangulator.hpp"
#include "components/mapping/local_bundle_adjuster.hpp"
#include "components/memory/memory_manager.hpp"
#include "components/memory/similarity_rehearsal.hpp"
#include "components/memory/sqlite_long_term_memory.hpp"
#include "components/memory/working_memory_store.hpp"
#include "components/odometry/external_odometry.hpp"
#include "components/odometry/frame_to_map_odometry.hpp"
#include "components/odometry/opencv_rgbd_odometry.hpp"
#include "components/place_recognition/hierarchical_vocabulary.hpp"
#include "components/place_recognition/incremental_vocabulary.hpp"
#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/place_recognition/keyframe_index_store.hpp"
#include "components/place_recognition/loop_detector.hpp"
#include "components/storage/keyframe_map_store.hpp"
#include "components/tracking/depth_landmark_creator.hpp"
#include "components/tracking/keyframe_decider.hpp"
#include "components/tracking/motion_model.hpp"
#include "components/tracking/pnp_relocalizer.hpp"
#include "components/tracking/pose_optimizer.hpp"
#include "components/tracking/projection_matcher.hpp"

namespace modslam {

void registerBuiltinComponents(ComponentRegistry& registry) {
  // F
  OrbExtractor::registerWith(registry);
  BriskExtractor::registerWith(registry);
  AkazeExtractor::registerWith(registry);
  RgbdDepthAssociation::registerWith(registry);
  StereoDepthAssociation::registerWith(registry);
  HierarchicalVocabulary::registerWith(registry);
  IncrementalVocabulary::registerWith(registry);
  // X
  MotionModel::registerWith(registry);
  PoseOptimizer::registerWith(registry);
  PnpRelocalizer::registerWith(registry);
  DepthLandmarkCreator::registerWith(registry);
  LandmarkTriangulator::registerWith(registry);
  ExternalOdometry::registerWith(registry);
  FrameToMapOdometry::registerWith(registry);
  OpenCvRgbdOdometry::registerWith(registry);
  // C
  ProjectionMatcher::registerWith(registry);
  EpipolarMatcher::registerWith(registry);
  LandmarkFuser::registerWith(registry);
  InvertedIndexLookup::registerWith(registry);
  LoopDetector::registerWith(registry);
  RigidLoopVerifier::registerWith(registry);
  BayesLoopDetector::registerWith(registry);
  // OE
  LocalBundleAdjuster::registerWith(registry);
  EssentialGraphOptimizer::registerWith(registry);
  PoseGraphOptimizer::registerWith(registry);
  // DM
  KeyframeDecider::registerWith(registry);
  LandmarkCuller::registerWith(registry);
  KeyframeCuller::registerWith(registry);
  SimilarityRehearsal::registerWith(registry);
  MemoryManager::registerWith(registry);
  // DS
  KeyframeMapStore::registerWith(registry);
  KeyframeIndexStore::registerWith(registry);
  SqliteLongTermMemory::registerWith(registry);
  WorkingMemoryStore::registerWith(registry);
}

const ComponentRegistry& builtinComponents() {
  static const ComponentRegistry registry = [] {
    ComponentRegistry r;
    registerBuiltinComponents(r);
    return r;
  }();
  return registry;
}

}  // namespace modslam
