// Writes to the daemon's topics, counting and logging the writes Fast DDS refuses (the first three of each
// kind, then every 100th) instead of stopping the daemon: a pose that cannot be written is lost, the next
// one may go through. Publisher thread only.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include <fastdds/dds/publisher/DataWriter.hpp>

namespace modslam {

class PublicationFailures {
 public:
  template <class Message>
  void write(eprosima::fastdds::dds::DataWriter* writer, Message& message, const char* what) {
    if (!writer->write(&message)) count(what);
  }
  template <class Message>
  void dispose(eprosima::fastdds::dds::DataWriter* writer, Message& key, const char* what) {
    if (writer->dispose(&key, eprosima::fastdds::dds::HANDLE_NIL) !=
        eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      count(what);
  }

  void count(const std::string& what);
  const std::map<std::string, std::uint64_t>& failures() const { return failures_; }

 private:
  std::map<std::string, std::uint64_t> failures_;
};

}  // namespace modslam
