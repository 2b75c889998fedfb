// Every built-in component, registered by name. A new component adds one line here (its registerWith) and
// becomes selectable from any composition YAML.
#pragma once

#include "core/composition/component_registry.hpp"

namespace modslam {

void registerBuiltinComponents(ComponentRegistry& registry);

// A registry with every built-in component, built once.
const ComponentRegistry& builtinComponents();

}  // namespace modslam
