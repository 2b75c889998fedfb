// The start-up descriptor contract between a thread group's extractor and the components that compare its
// descriptors: each group checks it once, where it assembles its slots, so that a composition pairing an
// extractor with a matcher that cannot take its descriptors stops before the first frame, naming the slot,
// instead of failing (or silently mismatching) at frame 500.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/entities/descriptor.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

// A filled slot whose component may compare descriptors.
struct DescriptorConsumer {
  std::string slot;                     // e.g. "features.matcher"
  std::string component;                // its registered name, e.g. "projection_matcher"
  const Component* instance = nullptr;  // nullptr: the optional slot is empty and is skipped
};

// The descriptors the extractor filling `extractor_slot` produces: its producedDescriptors(). Throws
// ConfigError naming the slot and component when it names none, since nothing could then be checked.
DescriptorKind producedDescriptors(const std::string& extractor_slot, const std::string& extractor_component,
                                   const Component& extractor);

// Throws ConfigError "<slot> (<component>) cannot take <kind> descriptors: <reason>" for the first consumer
// whose descriptorRefusal(produced) is not empty.
void checkDescriptorContract(const DescriptorKind& produced,
                             const std::vector<DescriptorConsumer>& consumers);

}  // namespace modslam
