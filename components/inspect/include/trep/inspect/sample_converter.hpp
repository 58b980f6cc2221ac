#pragma once
// A sample recorded under one version of a type, re-encoded as another version of it (e.g. the log's
// IDL to this build's): members are matched by name at every level, whatever their order; members
// only the recorded type has are dropped, members only the target has stay zero, false or empty,
// enums are matched by literal. Values are copied, never converted (a double stays that double).
#include <fastrtps/types/DynamicTypePtr.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace trep::inspect {

class SampleConverter {
 public:
  // Throws std::invalid_argument "TYPE.MEMBER: why" when a member of `needed` (names of the
  // target's top-level members) is not in `recorded` with the same shape, nested members included.
  SampleConverter(eprosima::fastrtps::types::DynamicType_ptr recorded, eprosima::fastrtps::types::DynamicType_ptr target,
                  const std::vector<std::string>& needed);
  ~SampleConverter();

  // Both types lay out their samples alike (same members in the same order): payloads pass as they are.
  bool same_layout() const;
  // The target's members that a recorded sample cannot fill, with why (e.g. "safe_stop: not recorded").
  const std::vector<std::string>& unfilled() const;
  // The payload (encapsulation header included) re-encoded as the target type. Throws
  // std::runtime_error if it does not decode as the recorded type or a value does not fit the
  // target (an enum literal it lacks), naming the member.
  std::vector<std::uint8_t> convert(const std::uint8_t* data, std::size_t size) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trep::inspect
