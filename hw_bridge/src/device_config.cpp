#include "trep/hw_bridge/device_config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "trep/components/config.hpp"
#include "trep/hw_bridge/protocol.hpp"
#include "trep/hw_bridge/state_estimator.hpp"

namespace trep::hw_bridge {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kInt32Max = 2147483647.0;

Endpoint endpoint(const config::Node& n, bool allow_port_zero, bool allow_remote) {
  Endpoint e;
  try {
    e = parse_endpoint(n.as_string());
  } catch (const std::invalid_argument& error) {
    n.fail(error.what());
  }
  if (!allow_port_zero && e.port == 0) n.fail("port 0 is not a fixed address");
  if (!allow_remote && !e.is_loopback())
    n.fail(fmt::format("{} is not a loopback address (transport.allow_remote: true permits it)", e.to_string()));
  return e;
}

model::Vec3 vec3(const config::Node& n) {
  const auto a = n.as_array<3>();
  return {a[0], a[1], a[2]};
}

}  // namespace

void expect_keys(const config::Node& map, std::initializer_list<const char*> allowed) { map.expect_only(allowed); }

double number_in(const config::Node& n, double min, double max) { return n.as_in(min, max); }

long integer_in(const config::Node& n, long min, long max) { return n.as_int_in(min, max); }

double DeviceConfig::gauge_range_m() const {
  return std::min(gauge_adc_max_counts - gauge_offset_counts, gauge_offset_counts - gauge_adc_min_counts) /
         gauge_counts_per_m;
}

DeviceConfig load_device_config(const std::string& path, const model::Limits& model_limits) {
  return parse_device_config(config::Node::load_file(path), model_limits);
}

DeviceConfig parse_device_config(const config::Node& root, const model::Limits& model_limits) {
  expect_keys(root, {"transport", "encoders", "gauge", "accelerometer", "limits", "tare", "homing", "estimator"});
  parse_state_estimator_config(root);  // the bridge reads it again; a bad section fails here, at load
  DeviceConfig c;

  const config::Node transport = root["transport"];
  expect_keys(transport, {"robot", "bridge", "allow_remote", "receive_timeout_s", "watchdog_periods",
                          "max_answer_age_periods"});
  const bool allow_remote = transport.get_bool("allow_remote", false);
  c.allow_remote = allow_remote;
  c.robot = endpoint(transport["robot"], false, allow_remote);
  c.bridge = endpoint(transport["bridge"], true, allow_remote);
  c.receive_timeout_s = number_in(transport["receive_timeout_s"], 1e-4, 10.0);
  c.watchdog_periods = static_cast<std::uint32_t>(integer_in(transport["watchdog_periods"], 1, 1000));
  c.max_answer_age_periods = static_cast<std::uint32_t>(
      integer_in(transport["max_answer_age_periods"], 1, std::min<long>(kMaxAnswerAgePeriods, c.watchdog_periods)));

  // Limits first: the encoder check needs the joint range.
  const config::Node limits = root["limits"];
  expect_keys(limits, {"q_min_deg", "q_max_deg", "dq_rad_s", "base_x_max_m"});
  const auto angles = [&](const char* key, const model::Vec3& fallback) {
    if (!limits.has(key)) return fallback;
    const config::Node n = limits[key];
    const model::Vec3 deg = vec3(n);
    if ((deg.array().abs() > 360).any()) n.fail("must be within +-360 deg");
    return model::Vec3(deg * kDegToRad);
  };
  c.q_min_rad = angles("q_min_deg", model_limits.q_min_rad);
  c.q_max_rad = angles("q_max_deg", model_limits.q_max_rad);
  if ((c.q_min_rad.array() >= c.q_max_rad.array()).any())
    limits[limits.has("q_max_deg") ? "q_max_deg" : "q_min_deg"].fail("q_min_deg must be below q_max_deg for every joint");
  if (limits.has("dq_rad_s")) {
    c.dq_max_rad_s = vec3(limits["dq_rad_s"]);
    if ((c.dq_max_rad_s.array() <= 0).any() || (c.dq_max_rad_s.array() > 100).any())
      limits["dq_rad_s"].fail("must be in (0, 100] rad/s for every joint");
  } else {
    c.dq_max_rad_s = model_limits.dq_rad_s;
  }
  c.base_x_max_m = limits["base_x_max_m"].as_positive_up_to(model::kMaxBaseDeflectionM);

  const config::Node enc = root["encoders"];
  expect_keys(enc, {"counts_per_rev", "counts_per_rad", "zero_offset_counts"});
  if (enc.has("counts_per_rev") == enc.has("counts_per_rad"))
    enc.fail("give exactly one of counts_per_rev and counts_per_rad");
  const config::Node scale = enc.has("counts_per_rev") ? enc["counts_per_rev"] : enc["counts_per_rad"];
  const double per_rad = enc.has("counts_per_rev") ? 1.0 / (2 * M_PI) : 1.0;
  if (!scale.is_sequence() || scale.size() != 3) scale.fail("expected a list of 3 numbers");
  const config::Node zero = enc["zero_offset_counts"];
  if (!zero.is_sequence() || zero.size() != 3) zero.fail("expected a list of 3 integers");
  for (int j = 0; j < 3; ++j) {
    const config::Node s = scale.at(j);
    // At least one count per radian; at most what an int32 can hold over a revolution.
    c.encoder_counts_per_rad[j] = number_in(s, 1.0 / per_rad, kInt32Max / M_PI / per_rad) * per_rad;
    c.encoder_zero_offset_counts[j] = static_cast<std::int32_t>(integer_in(zero.at(j), -2147483647L, 2147483647L));
    // Every angle within the limits must fit the packet's int32 counts.
    const double reach = std::max(std::abs(c.q_min_rad[j]), std::abs(c.q_max_rad[j]));
    if (c.encoder_counts_per_rad[j] * reach + std::abs(double(c.encoder_zero_offset_counts[j])) > kInt32Max)
      zero.at(j).fail("with this scale the joint range does not fit int32 counts");
  }

  const config::Node gauge = root["gauge"];
  expect_keys(gauge, {"counts_per_m", "offset_counts", "adc_min_counts", "adc_max_counts"});
  c.gauge_counts_per_m = number_in(gauge["counts_per_m"], 1.0, 1e12);
  c.gauge_adc_min_counts = static_cast<std::int32_t>(integer_in(gauge["adc_min_counts"], -2147483647L, 2147483646L));
  c.gauge_adc_max_counts =
      static_cast<std::int32_t>(integer_in(gauge["adc_max_counts"], c.gauge_adc_min_counts + 2L, 2147483647L));
  c.gauge_offset_counts = number_in(gauge["offset_counts"], c.gauge_adc_min_counts + 1.0, c.gauge_adc_max_counts - 1.0);
  // A limit the gauge cannot see would never trip.
  if (c.base_x_max_m >= c.gauge_range_m())
    limits["base_x_max_m"].fail(fmt::format("{} m is not inside the gauge's range ({:.6g} m from the offset)",
                                            c.base_x_max_m, c.gauge_range_m()));

  const config::Node accel = root["accelerometer"];
  expect_keys(accel, {"present", "counts_per_m_s2", "offset_counts"});
  c.accelerometer = accel["present"].as_bool();
  c.accel_counts_per_m_s2 = number_in(accel["counts_per_m_s2"], 1e-6, 1e12);
  c.accel_offset_counts = number_in(accel["offset_counts"], -kInt32Max, kInt32Max);

  const config::Node tare = root["tare"];
  expect_keys(tare, {"samples"});
  c.tare_samples = static_cast<std::uint32_t>(integer_in(tare["samples"], 1, 1000000));

  const config::Node homing = root["homing"];
  expect_keys(homing, {"max_rate_rad_s", "max_accel_rad_s2", "gain_1_s", "tolerance_deg"});
  c.homing_max_rate_rad_s = number_in(homing["max_rate_rad_s"], 1e-6, c.dq_max_rad_s.minCoeff());
  c.homing_max_accel_rad_s2 = number_in(homing["max_accel_rad_s2"], 1e-6, 1000.0);
  c.homing_gain_1_s = number_in(homing["gain_1_s"], 1e-6, 1000.0);
  c.homing_tolerance_rad = number_in(homing["tolerance_deg"], 1e-6, 10.0) * kDegToRad;
  return c;
}

Endpoint emulated_robot_endpoint(int domain_id) {
  return Endpoint{0x7F000001, static_cast<std::uint16_t>(31000 + 4 * domain_id)};
}

Endpoint emulated_bridge_endpoint(int domain_id) {
  return Endpoint{0x7F000001, static_cast<std::uint16_t>(emulated_robot_endpoint(domain_id).port + 1)};
}

}  // namespace trep::hw_bridge
