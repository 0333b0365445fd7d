#pragma once
// The rig's topics: names, generated type descriptors and the C type of each.
// QoS per topic lives in qos.hpp (one place).
#include <cstdint>

#include "calib_topics.h"

namespace calib::dds {

enum class TopicId : std::uint8_t {
  kStarTracker = 0,
  kGps,
  kCentroid,
  kTick,
  kAck,
  kConfig,
  kCatalogue,
  kEstimate,
  kHealth,
  kTruth,
  kExposureTruth,
  kCount
};

inline constexpr int kTopicCount = static_cast<int>(TopicId::kCount);

// DDS topic name of each topic ("calib_..."), e.g. for `ddsperf`-style tools.
const char* topic_name(TopicId id);
const dds_topic_descriptor_t* topic_descriptor(TopicId id);

// Message type -> topic.
template <class Msg>
struct TopicOf;
#define CALIB_DDS_TOPIC_OF(MSG, ID) \
  template <>                       \
  struct TopicOf<MSG> {             \
    static constexpr TopicId id = TopicId::ID; \
  }
CALIB_DDS_TOPIC_OF(calib_msg_StarTrackerAttitude, kStarTracker);
CALIB_DDS_TOPIC_OF(calib_msg_GpsFix, kGps);
CALIB_DDS_TOPIC_OF(calib_msg_CentroidBatch, kCentroid);
CALIB_DDS_TOPIC_OF(calib_msg_SimTick, kTick);
CALIB_DDS_TOPIC_OF(calib_msg_TickAck, kAck);
CALIB_DDS_TOPIC_OF(calib_msg_CalibrationConfig, kConfig);
CALIB_DDS_TOPIC_OF(calib_msg_MarkerCatalogue, kCatalogue);
CALIB_DDS_TOPIC_OF(calib_msg_CalibrationEstimate, kEstimate);
CALIB_DDS_TOPIC_OF(calib_msg_TaskHealth, kHealth);
CALIB_DDS_TOPIC_OF(calib_msg_Truth, kTruth);
CALIB_DDS_TOPIC_OF(calib_msg_ExposureTruth, kExposureTruth);
#undef CALIB_DDS_TOPIC_OF

}  // namespace calib::dds
