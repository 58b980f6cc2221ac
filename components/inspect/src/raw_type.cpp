#include "trep/inspect/raw_type.hpp"

#include <cstring>

namespace trep::inspect {

using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;

RawPubSubType::RawPubSubType(const std::string& type_name, bool keyed) {
  setName(type_name.c_str());
  // Initial payload size; larger samples are reallocated on receive.
  m_typeSize = 4096;
  // The key of a raw sample is unknown: keyed writers send it as the inline key hash.
  m_isGetKeyDefined = keyed;
  auto_fill_type_object(false);
  auto_fill_type_information(false);
}

bool RawPubSubType::serialize(void* data, SerializedPayload_t* payload) {
  const auto* sample = static_cast<RawSample*>(data);
  if (sample->bytes.size() < 4 || sample->bytes.size() > payload->max_size) return false;
  std::memcpy(payload->data, sample->bytes.data(), sample->bytes.size());
  payload->length = static_cast<std::uint32_t>(sample->bytes.size());
  payload->encapsulation = sample->bytes[1] == 1 ? CDR_LE : CDR_BE;
  return true;
}

bool RawPubSubType::deserialize(SerializedPayload_t* payload, void* data) {
  auto* sample = static_cast<RawSample*>(data);
  sample->bytes.assign(payload->data, payload->data + payload->length);
  return true;
}

std::function<std::uint32_t()> RawPubSubType::getSerializedSizeProvider(void* data) {
  return [data] { return static_cast<std::uint32_t>(static_cast<RawSample*>(data)->bytes.size()); };
}

void* RawPubSubType::createData() { return new RawSample(); }

void RawPubSubType::deleteData(void* data) { delete static_cast<RawSample*>(data); }

bool RawPubSubType::getKey(void*, InstanceHandle_t*, bool) { return false; }

}  // namespace trep::inspect
