#include "calib/dds/node.hpp"

#include <ctime>

namespace calib::dds {

double wall_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

dds_return_t first_error(std::initializer_list<const Entity*> entities) {
  for (const Entity* e : entities) {
    if (!e->ok()) return e->error();
  }
  return DDS_RETCODE_OK;
}

dds_return_t NodeCore::create(dds_domainid_t domain, const SecurityIdentity& security) {
  const dds_return_t rc = create_participant(domain, security, participant_);
  if (rc != DDS_RETCODE_OK) return rc;
  guard_ = GuardCondition(participant_);
  waitset_ = WaitSet(participant_);
  return first_error({&guard_, &waitset_});
}

dds_return_t NodeCore::attach(std::initializer_list<const Entity*> conditions) const {
  dds_attach_t tag = 0;
  for (const Entity* c : conditions) {
    const dds_return_t rc = waitset_.attach(*c, tag++);
    if (rc != DDS_RETCODE_OK) return rc;
  }
  return waitset_.attach(guard_, tag);
}

}  // namespace calib::dds
