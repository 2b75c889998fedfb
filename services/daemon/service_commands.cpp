#include "services/daemon/service_commands.hpp"

namespace modslam {

const char* commandResultName(CommandResult result) {
  switch (result) {
    case CommandResult::kOk:
      return "ok";
    case CommandResult::kBadRequest:
      return "bad_request";
    case CommandResult::kFailed:
      return "failed";
    case CommandResult::kUnavailable:
      return "unavailable";
  }
  return "unknown";
}

std::variant<ServiceCommand, CommandReplyText> parseServiceCommand(const std::string& name,
                                                                   const std::string& argument) {
  const auto refuse = [](const std::string& why) {
    return CommandReplyText{CommandResult::kBadRequest, why};
  };
  const auto without_argument =
      [&](ServiceCommand::Kind kind) -> std::variant<ServiceCommand, CommandReplyText> {
    if (!argument.empty()) return refuse("'" + name + "' takes no argument (got '" + argument + "')");
    return ServiceCommand{kind, {}, false};
  };
  if (name == "status") return without_argument(ServiceCommand::Kind::kStatus);
  if (name == "reset") return without_argument(ServiceCommand::Kind::kReset);
  if (name == "save") return ServiceCommand{ServiceCommand::Kind::kSave, argument, false};
  if (name == "load") {
    if (argument.empty()) return refuse("'load' needs the map file to load");
    return ServiceCommand{ServiceCommand::Kind::kLoad, argument, false};
  }
  if (name == "mode") {
    if (argument == "mapping") return ServiceCommand{ServiceCommand::Kind::kMode, {}, false};
    if (argument == "localization") return ServiceCommand{ServiceCommand::Kind::kMode, {}, true};
    return refuse("'mode' takes mapping or localization (got '" + argument + "')");
  }
  return refuse("unknown command '" + name +
                "' (save [file], load file, reset, mode mapping|localization, status)");
}

}  // namespace modslam
