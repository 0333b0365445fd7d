#pragma once
// QoS of every topic, reader and writer of the rig: the ONE place it is set.
// The table (and the reasons) is in qos.cpp and docs/dds.md.
#include <cstdint>

#include <dds/dds.h>
#include "calib/dds/topics.hpp"

namespace calib::dds {

enum class Role : std::uint8_t { kTopic, kWriter, kReader };

// The policies chosen for one (topic, role).
struct QosSpec {
  bool reliable{true};
  dds_duration_t max_blocking{DDS_SECS(10)};   // reliable writers: bound of a blocked write
  bool keep_all{true};                         // history kind
  std::int32_t depth{1};                       // keep-last depth (ignored for keep-all)
  bool transient_local{false};                 // durability (else volatile)
  std::int32_t durability_service_depth{1};    // keep-last depth kept for late joiners
};

QosSpec qos_spec(TopicId id, Role role);

// Owning dds_qos_t*. Null only if Cyclone could not allocate.
class Qos {
 public:
  Qos() : q_(dds_create_qos()) {}
  explicit Qos(const QosSpec& spec);
  ~Qos() {
    if (q_ != nullptr) dds_delete_qos(q_);
  }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  Qos(Qos&& o) noexcept : q_(o.q_) { o.q_ = nullptr; }
  Qos& operator=(Qos&& o) noexcept {
    if (this != &o) {
      if (q_ != nullptr) dds_delete_qos(q_);
      q_ = o.q_;
      o.q_ = nullptr;
    }
    return *this;
  }
  [[nodiscard]] const dds_qos_t* get() const { return q_; }
  [[nodiscard]] dds_qos_t* get() { return q_; }

 private:
  dds_qos_t* q_;
};

inline Qos make_qos(TopicId id, Role role) { return Qos(qos_spec(id, role)); }

}  // namespace calib::dds
