#include "core/composition/descriptor_contract.hpp"

#include "core/composition/parameters.hpp"

namespace modslam {

DescriptorKind producedDescriptors(const std::string& extractor_slot, const std::string& extractor_component,
                                   const Component& extractor) {
  const std::optional<DescriptorKind> kind = extractor.producedDescriptors();
  if (!kind)
    throw ConfigError(extractor_slot + " (" + extractor_component +
                      ") does not name the descriptors it produces, so the components comparing them cannot "
                      "be checked");
  return *kind;
}

void checkDescriptorContract(const DescriptorKind& produced,
                             const std::vector<DescriptorConsumer>& consumers) {
  for (const DescriptorConsumer& consumer : consumers) {
    if (!consumer.instance) continue;
    const std::string refusal = consumer.instance->descriptorRefusal(produced);
    if (!refusal.empty())
      throw ConfigError(consumer.slot + " (" + consumer.component + ") cannot take " + describe(produced) +
                        " descriptors: " + refusal);
  }
}

}  // namespace modslam
