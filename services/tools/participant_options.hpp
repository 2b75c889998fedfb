// The DDS command-line options every modslam process takes (--domain, --dds-profile,
// --dds-participant-profile), bound to the ParticipantOptions they fill, so all tools spell and check them
// alike.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "services/dds/dds_participant.hpp"

namespace modslam::dds {

inline void addParticipantOptions(CLI::App& app, ParticipantOptions& options) {
  app.add_option("--domain", options.domain, "DDS domain id")
      ->capture_default_str()
      ->check(CLI::Range(0, 232));
  auto* profile_file =
      app.add_option_function<std::string>(
             "--dds-profile", [&options](const std::string& file) { options.profile_file = file; },
             "Fast DDS XML profiles file (e.g. bringup/dds/profiles.xml)")
          ->check(CLI::ExistingFile);
  app.add_option("--dds-participant-profile", options.profile, "participant profile in --dds-profile")
      ->capture_default_str()
      ->needs(profile_file);
}

}  // namespace modslam::dds
