#pragma once
// Thin RAII wrappers of Cyclone's C entities. No exceptions: a constructor that
// fails leaves the object holding the (negative) Cyclone return code, which
// ok() / error() report; every operation returns a dds_return_t. Deleting an
// entity deletes its children, so declare a participant before the entities
// created from it (members are destroyed in reverse order).
#include <cstddef>
#include <cstdint>

#include <dds/dds.h>
#include "calib/dds/environment.hpp"
#include "calib/dds/qos.hpp"
#include "calib/dds/topics.hpp"

namespace calib::dds {

class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t h) : h_(h) {}
  ~Entity() { reset(); }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  Entity(Entity&& o) noexcept : h_(o.h_) { o.h_ = 0; }
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      h_ = o.h_;
      o.h_ = 0;
    }
    return *this;
  }

  [[nodiscard]] dds_entity_t get() const { return h_; }
  [[nodiscard]] bool ok() const { return h_ > 0; }
  // DDS_RETCODE_OK when ok(); the creation error otherwise (BAD_PARAMETER if never created).
  [[nodiscard]] dds_return_t error() const {
    return h_ > 0 ? DDS_RETCODE_OK : (h_ < 0 ? h_ : DDS_RETCODE_BAD_PARAMETER);
  }
  void reset() {
    if (h_ > 0) (void)dds_delete(h_);
    h_ = 0;
  }

 protected:
  dds_entity_t h_{0};
};

class Participant : public Entity {
 public:
  Participant() = default;
  explicit Participant(dds_domainid_t domain) : Participant(domain, nullptr) {}
  // With participant QoS (e.g. the DDS Security properties of security.hpp); Cyclone copies it.
  Participant(dds_domainid_t domain, const dds_qos_t* qos) : Entity(create(domain, qos)) {}

 private:
  // Every participant of the project is made here, so no process - program,
  // test or benchmark - starts Cyclone on a configuration that
  // cyclone_config_error() refuses: a missing or empty file, or the two-host
  // rig's namespace-only profile outside its namespaces. The programs check
  // first to name the file; this is the bound for everything else.
  static dds_entity_t create(dds_domainid_t domain, const dds_qos_t* qos) {
    if (cyclone_config_error() != nullptr) return DDS_RETCODE_PRECONDITION_NOT_MET;
    return dds_create_participant(domain, qos, nullptr);
  }
};

class Topic : public Entity {
 public:
  Topic() = default;
  Topic(const Participant& p, TopicId id) : Entity(create(p, id)) {}
  template <class Msg>
  static Topic of(const Participant& p) {
    return Topic(p, TopicOf<Msg>::id);
  }

 private:
  static dds_entity_t create(const Participant& p, TopicId id) {
    const Qos q = make_qos(id, Role::kTopic);
    return dds_create_topic(p.get(), topic_descriptor(id), topic_name(id), q.get(), nullptr);
  }
};

// Number of matched remote endpoints, or a negative return code.
inline std::int32_t publication_matched(dds_entity_t writer) {
  dds_publication_matched_status_t st{};
  const dds_return_t rc = dds_get_publication_matched_status(writer, &st);
  return rc < 0 ? rc : static_cast<std::int32_t>(st.current_count);
}
inline std::int32_t subscription_matched(dds_entity_t reader) {
  dds_subscription_matched_status_t st{};
  const dds_return_t rc = dds_get_subscription_matched_status(reader, &st);
  return rc < 0 ? rc : static_cast<std::int32_t>(st.current_count);
}

// True while `writer` is matched with `reader`: false once it was deleted or,
// after a crash, its participant's lease expired. When it cannot tell (an
// error, or more matched writers than it looks at) it says true: a writer is
// never taken for gone on a guess.
inline bool is_matched_publication(dds_entity_t reader, dds_instance_handle_t writer) {
  constexpr std::size_t kLooked = 64;
  dds_instance_handle_t hs[kLooked];
  const dds_return_t n = dds_get_matched_publications(reader, hs, kLooked);
  if (n < 0 || static_cast<std::size_t>(n) > kLooked) return true;
  for (dds_return_t i = 0; i < n; ++i) {
    if (hs[i] == writer) return true;
  }
  return false;
}

template <class Msg>
class Writer : public Entity {
 public:
  Writer() = default;
  // `topic` must outlive the writer (it is a child of the same participant).
  Writer(const Participant& p, const Topic& topic)
      : Entity(dds_create_writer(p.get(), topic.get(), make_qos(TopicOf<Msg>::id, Role::kWriter).get(), nullptr)) {}

  dds_return_t write(const Msg& m) const { return dds_write(h_, &m); }
  [[nodiscard]] std::int32_t matched() const { return publication_matched(h_); }
  // Blocks until every matched reliable reader acknowledged all samples, or timeout.
  dds_return_t wait_for_acks(dds_duration_t timeout) const { return dds_wait_for_acks(h_, timeout); }
};

template <class Msg>
class Reader : public Entity {
 public:
  Reader() = default;
  Reader(const Participant& p, const Topic& topic)
      : Entity(dds_create_reader(p.get(), topic.get(), make_qos(TopicOf<Msg>::id, Role::kReader).get(), nullptr)) {}
  [[nodiscard]] std::int32_t matched() const { return subscription_matched(h_); }
};

// Preallocated take buffer: dds_take copies (deserialises) into N structs owned
// here, so a take does not allocate on our side (Cyclone's internals may).
// take() returns the number of samples taken (valid and invalid; see valid()),
// or a negative return code.
template <class Msg, int N>
class TakeBuffer {
 public:
  TakeBuffer() {
    for (int i = 0; i < N; ++i) ptrs_[i] = &samples_[i];
  }
  TakeBuffer(const TakeBuffer&) = delete;
  TakeBuffer& operator=(const TakeBuffer&) = delete;

  dds_return_t take(const Reader<Msg>& r, int max = N) {
    if (max > N) max = N;
    if (max <= 0) return 0;
    const dds_return_t n = dds_take(r.get(), ptrs_, infos_, static_cast<size_t>(max), static_cast<uint32_t>(max));
    count_ = n > 0 ? n : 0;
    return n;
  }
  [[nodiscard]] int count() const { return count_; }
  [[nodiscard]] bool valid(int i) const { return infos_[i].valid_data; }
  // The sample's info; publication_handle tells which writer wrote it.
  [[nodiscard]] const dds_sample_info_t& info(int i) const { return infos_[i]; }
  [[nodiscard]] const Msg& operator[](int i) const { return samples_[i]; }
  static constexpr int capacity() { return N; }

 private:
  Msg samples_[N]{};
  void* ptrs_[N]{};
  dds_sample_info_t infos_[N]{};
  int count_{0};
};

class ReadCondition : public Entity {
 public:
  ReadCondition() = default;
  explicit ReadCondition(const Entity& reader) : Entity(dds_create_readcondition(reader.get(), DDS_ANY_STATE)) {}
};

class GuardCondition : public Entity {
 public:
  GuardCondition() = default;
  explicit GuardCondition(const Participant& p) : Entity(dds_create_guardcondition(p.get())) {}
  dds_return_t set(bool triggered) const { return dds_set_guardcondition(h_, triggered); }
  [[nodiscard]] bool triggered() const {
    bool t = false;
    return dds_read_guardcondition(h_, &t) == DDS_RETCODE_OK && t;
  }
};

class WaitSet : public Entity {
 public:
  WaitSet() = default;
  explicit WaitSet(const Participant& p) : Entity(dds_create_waitset(p.get())) {}
  dds_return_t attach(const Entity& e, dds_attach_t tag) const { return dds_waitset_attach(h_, e.get(), tag); }
  dds_return_t detach(const Entity& e) const { return dds_waitset_detach(h_, e.get()); }
  // Number of triggered entities (0 on timeout) or a negative return code.
  dds_return_t wait(dds_duration_t timeout) const { return dds_waitset_wait(h_, nullptr, 0, timeout); }
  dds_return_t wait(dds_attach_t* triggered, size_t n, dds_duration_t timeout) const {
    return dds_waitset_wait(h_, triggered, n, timeout);
  }
};

}  // namespace calib::dds
