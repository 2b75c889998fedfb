// A DataReaderListener that takes every available sample of one message type and hands it to a callback.
// One listener per reader, so the callback knows its type without looking at which reader fired (a
// transient-local sample can arrive before createReader() has even returned the reader's pointer).
#pragma once

#include <functional>
#include <utility>

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

namespace modslam::dds {

template <class Message>
class SampleListener : public eprosima::fastdds::dds::DataReaderListener {
 public:
  // Called on a Fast DDS thread, possibly concurrently with other readers' callbacks. `info.valid_data`
  // is false for instance-state notifications (e.g. a keyed instance disposed), whose message is empty.
  using Callback = std::function<void(const Message&, const eprosima::fastdds::dds::SampleInfo&)>;

  explicit SampleListener(Callback callback) : callback_(std::move(callback)) {}

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    Message message;
    eprosima::fastdds::dds::SampleInfo info;
    while (reader->take_next_sample(&message, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      callback_(message, info);
  }

 private:
  Callback callback_;
};

}  // namespace modslam::dds
