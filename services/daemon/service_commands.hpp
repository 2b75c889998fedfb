// The service commands modslamd answers (docs/topics.md, "Service commands"), parsed from a request's name
// and argument before anything is done, so that a malformed request is refused with a reason and never
// half acted on: save [file], load file, reset, mode mapping|localization, status.
#pragma once

#include <string>
#include <variant>

namespace modslam {

enum class CommandResult { kOk, kBadRequest, kFailed, kUnavailable };
const char* commandResultName(CommandResult result);  // "ok", "bad_request", "failed", "unavailable"

struct ServiceCommand {
  enum class Kind { kSave, kLoad, kReset, kMode, kStatus };
  Kind kind = Kind::kStatus;
  std::string file;           // save (empty: the daemon's map file), load
  bool localization = false;  // mode
};

struct CommandReplyText {
  CommandResult result = CommandResult::kOk;
  std::string message;
};

// A command, or (kBadRequest) why the request is not one.
std::variant<ServiceCommand, CommandReplyText> parseServiceCommand(const std::string& name,
                                                                   const std::string& argument);

}  // namespace modslam
