#include "calib/dds/topics.hpp"

namespace calib::dds {

const char* topic_name(TopicId id) {
  switch (id) {
    case TopicId::kStarTracker: return "calib_star_tracker";
    case TopicId::kGps: return "calib_gps";
    case TopicId::kCentroid: return "calib_centroid";
    case TopicId::kTick: return "calib_sim_tick";
    case TopicId::kAck: return "calib_tick_ack";
    case TopicId::kConfig: return "calib_config";
    case TopicId::kCatalogue: return "calib_catalogue";
    case TopicId::kEstimate: return "calib_estimate";
    case TopicId::kHealth: return "calib_health";
    case TopicId::kTruth: return "calib_truth";
    case TopicId::kExposureTruth: return "calib_exposure_truth";
    case TopicId::kCount: break;
  }
  return "calib_unknown";
}

const dds_topic_descriptor_t* topic_descriptor(TopicId id) {
  switch (id) {
    case TopicId::kStarTracker: return &calib_msg_StarTrackerAttitude_desc;
    case TopicId::kGps: return &calib_msg_GpsFix_desc;
    case TopicId::kCentroid: return &calib_msg_CentroidBatch_desc;
    case TopicId::kTick: return &calib_msg_SimTick_desc;
    case TopicId::kAck: return &calib_msg_TickAck_desc;
    case TopicId::kConfig: return &calib_msg_CalibrationConfig_desc;
    case TopicId::kCatalogue: return &calib_msg_MarkerCatalogue_desc;
    case TopicId::kEstimate: return &calib_msg_CalibrationEstimate_desc;
    case TopicId::kHealth: return &calib_msg_TaskHealth_desc;
    case TopicId::kTruth: return &calib_msg_Truth_desc;
    case TopicId::kExposureTruth: return &calib_msg_ExposureTruth_desc;
    case TopicId::kCount: break;
  }
  return nullptr;
}

}  // namespace calib::dds
