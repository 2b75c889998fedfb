// The client side of modslamd's service commands (docs/topics.md, "Service commands"): writes a request on
// modslam/commands with this client's name and a fresh correlation id, and waits for the reply on
// modslam/command_replies that carries both (other clients' replies are ignored). Used by modslam_ctl and
// the tests. One request at a time per client.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "modslam_idl/slamPubSubTypes.h"
#include "services/dds/dds_participant.hpp"
#include "services/dds/sample_listener.hpp"

namespace modslam::dds {

class CommandClient {
 public:
  // `client` names this client in the requests (unique among the clients of one daemon).
  CommandClient(Participant& participant, std::string client);
  ~CommandClient();
  CommandClient(const CommandClient&) = delete;
  CommandClient& operator=(const CommandClient&) = delete;

  // Waits until a daemon reads the commands topic and writes the replies one; false on timeout.
  bool waitForService(std::chrono::milliseconds timeout) const;
  // The daemon's reply, or nullopt when none came within `timeout`.
  std::optional<msg::CommandReply> send(const std::string& name, const std::string& argument,
                                        std::chrono::milliseconds timeout);

 private:
  void received(const msg::CommandReply& reply);

  const std::string client_;
  std::uint64_t next_id_;
  fdds::DataWriter* writer_ = nullptr;
  std::unique_ptr<SampleListener<msg::CommandReply>> listener_;
  fdds::DataReader* reader_ = nullptr;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::uint64_t awaited_ = 0;
  std::optional<msg::CommandReply> reply_;
};

}  // namespace modslam::dds
