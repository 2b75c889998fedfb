#include "services/dds/command_client.hpp"

#include <random>
#include <thread>

namespace modslam::dds {

CommandClient::CommandClient(Participant& participant, std::string client)
    : client_(std::move(client)), next_id_(std::random_device{}() | 1) {
  writer_ = participant.createWriter<msg::CommandPubSubType>(topics::kCommands);
  listener_ = std::make_unique<SampleListener<msg::CommandReply>>(
      [this](const msg::CommandReply& reply, const fdds::SampleInfo& info) {
        if (info.valid_data) received(reply);
      });
  reader_ = participant.createReader<msg::CommandReplyPubSubType>(topics::kCommandReplies, listener_.get());
}

CommandClient::~CommandClient() {
  reader_->set_listener(nullptr, fdds::StatusMask::none());
}

bool CommandClient::waitForService(std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    fdds::PublicationMatchedStatus readers;
    writer_->get_publication_matched_status(readers);
    fdds::SubscriptionMatchedStatus writers;
    reader_->get_subscription_matched_status(writers);
    if (readers.current_count > 0 && writers.current_count > 0) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

void CommandClient::received(const msg::CommandReply& reply) {
  std::lock_guard lock(mutex_);
  if (reply.client() != client_ || reply.correlation_id() != awaited_) return;
  reply_ = reply;
  arrived_.notify_all();
}

std::optional<msg::CommandReply> CommandClient::send(const std::string& name, const std::string& argument,
                                                     std::chrono::milliseconds timeout) {
  msg::Command request;
  request.client(client_);
  request.name(name);
  request.argument(argument);
  std::unique_lock lock(mutex_);
  awaited_ = next_id_++;
  request.correlation_id(awaited_);
  reply_.reset();
  lock.unlock();
  if (!writer_->write(&request)) throw DdsError("the command '" + name + "' could not be written");
  lock.lock();
  arrived_.wait_for(lock, timeout, [&] { return reply_.has_value(); });
  return reply_;
}

}  // namespace modslam::dds
