// The registry maps component names to factories, per role interface. A composition YAML names, for each
// slot, the component and its parameters; `create` builds it and rejects unknown names and unread (misspelt)
// parameters with a message naming the key.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <typeindex>
#include <vector>

#include "core/composition/composition.hpp"
#include "core/composition/parameters.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry {
 public:
  template <class Interface>
  using Factory = std::function<std::unique_ptr<Interface>(Parameters&)>;

  // Registers `name` for `Interface`; a second registration of the same name for the same interface throws.
  template <class Interface>
  void add(const std::string& name, const std::string& summary, Factory<Interface> factory) {
    auto& entries = table_[std::type_index(typeid(Interface))];
    if (entries.count(name)) throw ConfigError("component '" + name + "' registered twice for one slot type");
    entries[name] = Entry{summary, [factory = std::move(factory)](Parameters& p) -> std::shared_ptr<void> {
                            return std::shared_ptr<Interface>(factory(p));
                          }};
  }

  // Convenience for the common case: a class constructible from Parameters&.
  template <class Interface, class Implementation>
  void add(const std::string& name, const std::string& summary) {
    add<Interface>(name, summary, [](Parameters& p) -> std::unique_ptr<Interface> {
      return std::make_unique<Implementation>(p);
    });
  }

  template <class Interface>
  std::shared_ptr<Interface> create(const SlotConfig& slot) const {
    const auto& entry = find(std::type_index(typeid(Interface)), slot, roleName(Interface::kRole));
    Parameters parameters = slot.parameters;
    auto component = std::static_pointer_cast<Interface>(entry.factory(parameters));
    parameters.finish();
    return component;
  }

  template <class Interface>
  std::vector<std::string> names() const {
    std::vector<std::string> result;
    if (auto it = table_.find(std::type_index(typeid(Interface))); it != table_.end())
      for (const auto& [name, entry] : it->second)
        result.push_back(name);
    return result;
  }

  // name -> summary, for every interface; used by `--list-components`.
  std::vector<std::pair<std::string, std::string>> catalogue() const;

 private:
  struct Entry {
    std::string summary;
    std::function<std::shared_ptr<void>(Parameters&)> factory;
  };
  const Entry& find(std::type_index interface, const SlotConfig& slot, std::string_view role) const;

  std::map<std::type_index, std::map<std::string, Entry>> table_;
};

}  // namespace modslam
