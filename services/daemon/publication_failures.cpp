#include "services/daemon/publication_failures.hpp"

#include "core/logging/log.hpp"

namespace modslam {

void PublicationFailures::count(const std::string& what) {
  const std::uint64_t failures = ++failures_[what];
  if (failures <= 3 || failures % 100 == 0)
    log::get("daemon")->warn("could not write {} ({} failures so far)", what, failures);
}

}  // namespace modslam
