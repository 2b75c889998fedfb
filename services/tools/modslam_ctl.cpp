// modslam_ctl: sends one service command to a running modslamd and prints its reply (docs/topics.md,
// "Service commands"): save [file], load file, reset, mode mapping|localization, status. Exit status 0 for
// an OK reply, 1 for an error reply (printed with its reason), 3 when no daemon answered in time.
#include <iostream>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include "services/dds/command_client.hpp"
#include "services/tools/participant_options.hpp"

using namespace modslam;

namespace {
const char* resultName(msg::CommandResult result) {
  switch (result) {
    case msg::CommandResult::COMMAND_OK:
      return "ok";
    case msg::CommandResult::COMMAND_BAD_REQUEST:
      return "bad request";
    case msg::CommandResult::COMMAND_FAILED:
      return "failed";
    case msg::CommandResult::COMMAND_UNAVAILABLE:
      return "unavailable";
  }
  return "unknown result";
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Send a service command to modslamd: save [file], load file, reset, mode mapping|localization, "
      "status"};
  modslam::dds::ParticipantOptions participant_options;
  participant_options.name = "modslam_ctl";
  modslam::dds::addParticipantOptions(app, participant_options);
  std::string command, argument;
  double timeout_s = 5;
  app.add_option("command", command, "save, load, reset, mode or status")->required();
  app.add_option("argument", argument, "the file (save, load) or the mode (mapping, localization)");
  app.add_option("--timeout", timeout_s, "seconds to wait for a daemon and for its reply")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  try {
    modslam::dds::Participant participant(participant_options);
    char host[64] = "host";
    ::gethostname(host, sizeof host - 1);
    modslam::dds::CommandClient client(participant,
                                       "modslam_ctl@" + std::string(host) + ":" + std::to_string(::getpid()));
    const auto timeout = std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000));
    if (!client.waitForService(timeout)) {
      std::cerr << "modslam_ctl: no modslamd answers on DDS domain " << participant_options.domain
                << " within " << timeout_s << " s\n";
      return 3;
    }
    const auto reply = client.send(command, argument, timeout);
    if (!reply) {
      std::cerr << "modslam_ctl: no reply to '" << command << "' within " << timeout_s << " s\n";
      return 3;
    }
    const bool ok = reply->result() == msg::CommandResult::COMMAND_OK;
    (ok ? std::cout : std::cerr) << resultName(reply->result()) << ": " << reply->message() << "\n";
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "modslam_ctl: " << e.what() << "\n";
    return 1;
  }
}
