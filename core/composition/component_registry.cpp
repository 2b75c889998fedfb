#include "core/composition/component_registry.hpp"

namespace modslam {

const ComponentRegistry::Entry& ComponentRegistry::find(std::type_index interface, const SlotConfig& slot,
                                                        std::string_view role) const {
  const auto table = table_.find(interface);
  std::string available;
  if (table != table_.end()) {
    if (auto it = table->second.find(slot.component); it != table->second.end()) return it->second;
    for (const auto& [name, entry] : table->second)
      available += (available.empty() ? "" : ", ") + name;
  }
  throw ConfigError(slot.path + ".component: unknown component '" + slot.component + "' for this " +
                    std::string(role) + " slot (available: " + (available.empty() ? "none" : available) +
                    ")");
}

std::vector<std::pair<std::string, std::string>> ComponentRegistry::catalogue() const {
  std::vector<std::pair<std::string, std::string>> result;
  for (const auto& [type, entries] : table_)
    for (const auto& [name, entry] : entries)
      result.emplace_back(name, entry.summary);
  return result;
}

}  // namespace modslam
