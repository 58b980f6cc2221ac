#pragma once
// A pass-through topic type: registered under a writer's type name, it hands over the serialized
// payload as it arrived (4-byte encapsulation header included) without decoding it. It announces
// no type information, so Fast DDS matches it with typed writers by type name.
#include <fastdds/dds/topic/TopicDataType.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace trep::inspect {

struct RawSample {
  std::vector<std::uint8_t> bytes;
};

class RawPubSubType : public eprosima::fastdds::dds::TopicDataType {
 public:
  // `keyed`: the topic kind of the writers to match (a keyed writer matches keyed readers only).
  explicit RawPubSubType(const std::string& type_name, bool keyed = false);
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override;
  void deleteData(void* data) override;
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) override;
  // Unbounded: the reader does not use data-sharing and payloads of any size pass.
  bool is_bounded() const override { return false; }
  bool is_plain() const override { return false; }
};

}  // namespace trep::inspect
