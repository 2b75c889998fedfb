// A composition is data: a YAML file naming the component that fills each slot of the pipeline, with its
// parameters, e.g.
//
//   composition: orbslam2
//   features:
//     extractor: {component: orb_extractor, params: {features: 1000}}
//
// Sections (features, tracking, mapping, ...) hold slots; a slot is a map with `component` and optional
// `params`. Pipelines ask for the slots they have; `finish()` then rejects any section or slot nobody asked
// for. `extends: other.yaml` starts from another file and overrides it key by key; changing a slot's
// component replaces that slot whole. `extends: [a.yaml, b.yaml]` merges several, each over the ones before
// it, so a block of its own (bringup/compositions/features.yaml) can be shared by two compositions, or one
// override file added to configs of either. Paths are relative to the file that names them.
#pragma once

#include <filesystem>
#include <set>
#include <string>

#include <yaml-cpp/yaml.h>

#include "core/composition/parameters.hpp"

namespace modslam {

struct SlotConfig {
  std::string path;       // e.g. "features.extractor"
  std::string component;  // registered name
  Parameters parameters;
};

class Composition {
 public:
  // Throws ConfigError naming the file for unreadable or non-map YAML; resolves `extends` (a cycle, a chain
  // of more than 9 files or a malformed `extends` is an error naming the file that says it).
  static Composition load(const std::filesystem::path& file);
  static Composition parse(const std::string& yaml_text, const std::string& origin = "<string>");

  const std::string& name() const { return name_; }
  const std::string& origin() const { return origin_; }

  // The slot `section.slot`; throws ConfigError if missing or without `component`.
  SlotConfig slot(const std::string& section, const std::string& slot);
  bool hasSlot(const std::string& section, const std::string& slot) const;
  // Free-form settings of a section that are not slots (e.g. queue capacities), checked like parameters.
  Parameters settings(const std::string& section);
  // The raw node of a top-level key not interpreted by the composition itself (e.g. "camera").
  YAML::Node raw(const std::string& key);

  // Throws ConfigError for any top-level key or slot that was never asked for.
  void finish() const;

 private:
  Composition(YAML::Node root, std::string origin);

  YAML::Node root_;
  std::string origin_;
  std::string name_;
  std::set<std::string> used_;  // "section" and "section.slot" entries that were asked for
};

}  // namespace modslam
