// StateEstimator against the exact Simbody plant seen through the emulator's sensors: RMS errors
// and delays of every estimate on the scenario (closed loop on the measured positions) and on a
// smooth open-loop motion, lost packets, polynomial exactness, no allocation, and the config.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

#include "../../bench/alloc_counter.hpp"
#include "../support/programs.hpp"
#include "../support/sensor_run.hpp"
#include "../support/test_model.hpp"
#include "trep/components/config.hpp"
#include "trep/hw_bridge/device_config.hpp"
#include "trep/hw_bridge/state_estimator.hpp"

using namespace trep;
using namespace trep::hw_bridge;
using test_support::SensorMotion;
using test_support::SensorSample;

namespace {

constexpr double kPeriodS = 0.001;
constexpr int kSettlePeriods = 100;  // the windows fill; errors are taken after this

// Measured with the defaults (PROTOCOL.md "What the bridge publishes"), with margin for seeds.
constexpr double kJointRateRms_rad_s = 0.004;         // measured 0.0019-0.0033
constexpr double kBaseRateRms_m_s = 1.2e-4;           // measured 8.4e-5-8.8e-5
constexpr double kJointAccelerationRms_rad_s2 = 0.1;  // smooth motion; measured 0.055-0.065
constexpr double kBaseAccelerationRms_m_s2 = 0.006;   // smooth motion; measured 0.0033
// On the scenario most of the acceleration error is motion no 1 kHz sampling resolves (the rate
// servo's response to each period's new command): the noise part alone is bounded here.
constexpr double kJointAccelerationNoiseRms_rad_s2 = 0.12;    // measured 0.06-0.08
constexpr double kBaseAccelerationNoiseRms_m_s2 = 0.004;      // measured 0.0023
constexpr double kScenarioJointAccelerationRms_rad_s2 = 0.7;  // measured 0.30-0.50, of which ~all unresolvable
constexpr double kScenarioBaseAccelerationRms_m_s2 = 0.03;    // measured 0.020
constexpr double kDelayTolerance_periods = 0.75;              // best-fitting delay vs the stated one
constexpr double kAccelerometerRms_m_s2 = 0.012;              // its noise sigma 0.01 and 1 mm/s^2 counts
constexpr double kPolynomialExactness = 1e-9;                 // relative, on exact polynomial motion
constexpr double kLossDegradation = 1.3;                      // RMS with 2 % loss and bursts vs without

// Each run once per process (ctest runs every test in its own).
const std::vector<SensorSample>& run(SensorMotion motion) {
  if (motion == SensorMotion::Scenario) {
    static const std::vector<SensorSample> scenario = test_support::sensor_run({SensorMotion::Scenario, 4000});
    return scenario;
  }
  static const std::vector<SensorSample> sines = test_support::sensor_run({SensorMotion::Sines, 4000});
  return sines;
}

// The estimates of one run, and of the same estimator fed the exact (unquantized, noiseless)
// positions: their difference is the part of the error that the sensors cause.
struct Estimates {
  std::vector<EstimatedState> noisy, exact;
  std::vector<bool> received;  // false: the packet was lost (its estimate is the previous one's)
};

Estimates estimate(const std::vector<SensorSample>& samples, const StateEstimatorConfig& config = {},
                   const std::function<bool(int)>& lost = nullptr) {
  StateEstimator noisy(config, kPeriodS), exact(config, kPeriodS);
  Estimates e;
  for (int k = 0; k < static_cast<int>(samples.size()); ++k) {
    const bool drop = k > 0 && lost && lost(k);
    e.received.push_back(!drop);
    if (!drop) {
      noisy.update(samples[k].measured);
      Measurement truth = samples[k].measured;
      truth.q_rad = samples[k].truth.q;
      truth.base_x_m = samples[k].truth.base_x_m;
      exact.update(truth);
    }
    e.noisy.push_back(noisy.estimate());
    e.exact.push_back(exact.estimate());
  }
  return e;
}

using Signal = std::function<double(int)>;  // value at sample k

// The signal at time (k - delay) T, linearly between samples (delay may be fractional).
double at(const Signal& s, double k, int n) {
  const int i = static_cast<int>(std::floor(k));
  if (i < 0 || i + 1 >= n) return s(std::max(0, std::min(n - 1, i)));
  const double f = k - i;
  return (1 - f) * s(i) + f * s(i + 1);
}

double rms(const Signal& estimate, const Signal& truth, double delay, int n,
           const std::vector<bool>* received = nullptr) {
  double sum = 0;
  int count = 0;
  for (int k = kSettlePeriods; k < n; ++k) {
    if (received && !(*received)[k]) continue;
    const double e = estimate(k) - at(truth, k - delay, n);
    sum += e * e;
    ++count;
  }
  return std::sqrt(sum / count);
}

// The delay [periods] at which the estimate best matches the truth, to a quarter period.
double best_delay(const Signal& estimate, const Signal& truth, int n) {
  double best = 0, best_rms = INFINITY;
  for (double d = -2; d <= 30; d += 0.25) {
    const double r = rms(estimate, truth, d, n);
    if (r < best_rms) best_rms = r, best = d;
  }
  return best;
}

// Exact mean acceleration over [t_k, t_(k+1)]: the acceleration at t_k + T/2 for smooth motion.
Signal mean_acceleration(const std::vector<SensorSample>& s, int channel) {
  return [&s, channel](int k) {
    const auto rate = [&](int i) { return channel < 3 ? s[i].truth.dq[channel] : s[i].truth.base_dx_m_s; };
    return k + 1 < static_cast<int>(s.size()) ? (rate(k + 1) - rate(k)) / kPeriodS : 0.0;
  };
}
// Estimate k against the mean acceleration at t_k - delay T: mean_acceleration index k - delay - 1/2.
constexpr double kMeanAccelerationOffset = 0.5;

const char* kChannel[4] = {"q1", "q2", "q3", "x_b"};

}  // namespace

TEST(StateEstimator, RatesOnTheScenarioAndTheSmoothMotion) {
  for (SensorMotion motion : {SensorMotion::Scenario, SensorMotion::Sines}) {
    const std::vector<SensorSample>& s = run(motion);
    const Estimates e = estimate(s);
    const StateEstimator reference({}, kPeriodS);
    const int n = static_cast<int>(s.size());
    for (int c = 0; c < 4; ++c) {
      const Signal est = [&](int k) { return c < 3 ? e.noisy[k].state.dq[c] : e.noisy[k].state.base_dx_m_s; };
      const Signal truth = [&](int k) { return c < 3 ? s[k].truth.dq[c] : s[k].truth.base_dx_m_s; };
      // The raw difference of the measurement, half a period late: what the filter improves on.
      const Signal raw = [&](int k) {
        const auto pos = [&](int i) { return c < 3 ? s[i].measured.q_rad[c] : s[i].measured.base_x_m; };
        return k > 0 ? (pos(k) - pos(k - 1)) / kPeriodS : 0.0;
      };
      const double r = rms(est, truth, reference.rate_delay_periods(), n);
      const double delay = best_delay(est, truth, n);
      std::printf("%s rate %s: rms %.3g (raw difference %.3g), best delay %.2f periods\n",
                  motion == SensorMotion::Scenario ? "scenario" : "sines", kChannel[c], r, rms(raw, truth, 0.5, n),
                  delay);
      EXPECT_LT(r, c < 3 ? kJointRateRms_rad_s : kBaseRateRms_m_s) << kChannel[c];
      EXPECT_NEAR(delay, reference.rate_delay_periods(), kDelayTolerance_periods) << kChannel[c];
    }
  }
}

TEST(StateEstimator, AccelerationsOnTheSmoothMotion) {
  const std::vector<SensorSample>& s = run(SensorMotion::Sines);
  StateEstimatorConfig no_accelerometer;
  no_accelerometer.use_accelerometer = false;
  const Estimates e = estimate(s, no_accelerometer);
  const StateEstimator reference(no_accelerometer, kPeriodS);
  const int n = static_cast<int>(s.size());
  const double delay = reference.acceleration_delay_periods();
  for (int c = 0; c < 4; ++c) {
    const Signal est = [&](int k) { return c < 3 ? e.noisy[k].ddq_rad_s2[c] : e.noisy[k].base_ddx_m_s2; };
    const Signal truth = mean_acceleration(s, c);
    const double r = rms(est, truth, delay + kMeanAccelerationOffset, n);
    const double best = best_delay(est, truth, n) - kMeanAccelerationOffset;
    std::printf("sines acceleration %s: rms %.3g vs the period mean, best delay %.2f periods\n", kChannel[c], r, best);
    EXPECT_LT(r, c < 3 ? kJointAccelerationRms_rad_s2 : kBaseAccelerationRms_m_s2) << kChannel[c];
    EXPECT_NEAR(best, delay, kDelayTolerance_periods) << kChannel[c];
  }
}

TEST(StateEstimator, AccelerationsOnTheScenario) {
  const std::vector<SensorSample>& s = run(SensorMotion::Scenario);
  StateEstimatorConfig no_accelerometer;
  no_accelerometer.use_accelerometer = false;
  const Estimates e = estimate(s, no_accelerometer);
  const int n = static_cast<int>(s.size());
  const double delay = StateEstimator(no_accelerometer, kPeriodS).acceleration_delay_periods();
  for (int c = 0; c < 4; ++c) {
    const auto pick = [c](const EstimatedState& x) { return c < 3 ? x.ddq_rad_s2[c] : x.base_ddx_m_s2; };
    const Signal est = [&](int k) { return pick(e.noisy[k]); };
    const Signal exact_input = [&](int k) { return pick(e.exact[k]); };
    const Signal truth = mean_acceleration(s, c);
    const Signal instantaneous = [&](int k) { return c < 3 ? s[k].ddz[c + 1] : s[k].ddz[0]; };
    const double r = rms(est, truth, delay + kMeanAccelerationOffset, n);
    const double noise = rms(est, exact_input, 0, n);
    std::printf("scenario acceleration %s: rms %.3g vs the period mean (noise part %.3g), %.3g vs the t_k^- value\n",
                kChannel[c], r, noise, rms(est, instantaneous, delay, n));
    EXPECT_LT(r, c < 3 ? kScenarioJointAccelerationRms_rad_s2 : kScenarioBaseAccelerationRms_m_s2) << kChannel[c];
    EXPECT_LT(noise, c < 3 ? kJointAccelerationNoiseRms_rad_s2 : kBaseAccelerationNoiseRms_m_s2) << kChannel[c];
  }
}

TEST(StateEstimator, TheAccelerometerIsPublishedUndelayed) {
  const std::vector<SensorSample>& s = run(SensorMotion::Scenario);
  const Estimates e = estimate(s);
  const int n = static_cast<int>(s.size());
  const Signal est = [&](int k) { return e.noisy[k].base_ddx_m_s2; };
  const Signal truth = [&](int k) { return s[k].ddz[0]; };
  EXPECT_LT(rms(est, truth, 0, n), kAccelerometerRms_m_s2);
  EXPECT_TRUE(e.noisy.back().base_ddx_measured);
  StateEstimator estimator({}, kPeriodS);
  estimator.update(s[0].measured);
  EXPECT_EQ(estimator.base_acceleration_delay_periods(), 0.0);
  EXPECT_EQ(estimator.acceleration_delay_periods(), StateEstimatorConfig().acceleration.lag_periods);
}

TEST(StateEstimator, LostPacketsAreLongerIntervals) {
  const std::vector<SensorSample>& s = run(SensorMotion::Sines);
  std::mt19937_64 rng(7);
  std::vector<bool> lose(s.size(), false);
  std::bernoulli_distribution loss(0.02);
  for (std::size_t k = 0; k < s.size(); ++k) lose[k] = loss(rng);
  for (int k = 2000; k < 2010; ++k) lose[k] = true;  // a burst of 10
  StateEstimatorConfig config;
  config.use_accelerometer = false;
  const Estimates clean = estimate(s, config);
  const Estimates lossy = estimate(s, config, [&](int k) { return lose[k]; });
  const int n = static_cast<int>(s.size());
  const StateEstimator reference(config, kPeriodS);
  for (int c = 0; c < 4; ++c) {
    const auto rate = [c](const EstimatedState& x) { return c < 3 ? x.state.dq[c] : x.state.base_dx_m_s; };
    const auto acc = [c](const EstimatedState& x) { return c < 3 ? x.ddq_rad_s2[c] : x.base_ddx_m_s2; };
    const Signal truth = [&](int k) { return c < 3 ? s[k].truth.dq[c] : s[k].truth.base_dx_m_s; };
    const double r_clean = rms([&](int k) { return rate(clean.noisy[k]); }, truth, reference.rate_delay_periods(), n);
    const double r_lossy =
        rms([&](int k) { return rate(lossy.noisy[k]); }, truth, reference.rate_delay_periods(), n, &lossy.received);
    const Signal a_truth = mean_acceleration(s, c);
    const double delay = reference.acceleration_delay_periods() + kMeanAccelerationOffset;
    const double a_clean = rms([&](int k) { return acc(clean.noisy[k]); }, a_truth, delay, n);
    const double a_lossy = rms([&](int k) { return acc(lossy.noisy[k]); }, a_truth, delay, n, &lossy.received);
    std::printf("2 %% loss %s: rate rms %.3g (no loss %.3g), acceleration rms %.3g (no loss %.3g)\n", kChannel[c],
                r_lossy, r_clean, a_lossy, a_clean);
    EXPECT_LT(r_lossy, kLossDegradation * r_clean) << kChannel[c];
    EXPECT_LT(a_lossy, kLossDegradation * a_clean) << kChannel[c];
  }
  EXPECT_TRUE(lossy.noisy[2010].rates_valid);  // a 10-period burst does not empty the windows
}

// Exact polynomial motion (no quantization): each fit returns the derivative at its lag exactly,
// also with samples missing.
TEST(StateEstimator, ExactOnPolynomialsOfItsDegreeWithGaps) {
  StateEstimatorConfig config;
  config.use_accelerometer = false;
  StateEstimator estimator(config, kPeriodS);
  const auto cubic = [](double t) { return 0.3 + 1.2 * t - 4.0 * t * t + 9.0 * t * t * t; };  // rate fit: degree 3
  const auto quartic = [](double t) { return -0.1 + 0.5 * t + 2.0 * t * t - 3.0 * t * t * t + 7.0 * t * t * t * t; };
  const auto d1 = [](double t) { return 1.2 - 8.0 * t + 27.0 * t * t; };
  const auto d2q = [](double t) { return 4.0 - 18.0 * t + 84.0 * t * t; };
  Measurement m;
  for (std::uint64_t seq = 1; seq <= 400; ++seq) {
    if (seq > 1 && (seq % 7 == 0 || (seq >= 200 && seq < 205))) continue;  // lost
    const double t = static_cast<double>(seq) * kPeriodS;
    m.seq = seq;
    m.q_rad = {cubic(t), quartic(t), 2.0 + cubic(t)};
    m.base_x_m = 1e-3 * quartic(t);
    const EstimatedState& e = estimator.update(m);
    if (seq < 120) continue;
    ASSERT_TRUE(e.rates_valid && e.accelerations_valid) << seq;
    const double t_rate = t - config.rate.lag_periods * kPeriodS;
    const double t_acc = t - config.acceleration.lag_periods * kPeriodS;
    EXPECT_NEAR(e.state.dq[0], d1(t_rate), kPolynomialExactness * std::abs(d1(t_rate)) + 1e-9) << seq;
    EXPECT_NEAR(e.state.dq[2], d1(t_rate), kPolynomialExactness * std::abs(d1(t_rate)) + 1e-9) << seq;
    EXPECT_NEAR(e.ddq_rad_s2[1], d2q(t_acc), kPolynomialExactness * std::abs(d2q(t_acc)) + 1e-7) << seq;
    EXPECT_NEAR(e.base_ddx_m_s2, 1e-3 * d2q(t_acc), kPolynomialExactness * std::abs(d2q(t_acc)) * 1e-3 + 1e-10) << seq;
    EXPECT_EQ(e.state.q, m.q_rad);  // the measurement itself
  }
}

TEST(StateEstimator, StartOutageRestartAndNonFinite) {
  StateEstimator estimator({}, kPeriodS);
  Measurement m;
  m.seq = 10;
  m.q_rad = {1.0, 2.0, 3.0};
  m.has_base_ddx = true;
  m.base_ddx_m_s2 = 0.25;
  const auto ramp = [&](std::uint64_t seq) {
    m.seq = seq;
    m.q_rad = {1.0 + 0.5 * static_cast<double>(seq) * kPeriodS, 2.0, 3.0};
    return estimator.update(m);
  };
  EstimatedState e = ramp(10);
  EXPECT_FALSE(e.rates_valid);
  EXPECT_EQ(e.state.dq, model::Vec3::Zero());
  EXPECT_EQ(e.base_ddx_m_s2, 0.25);  // measured from the first packet on
  EXPECT_TRUE(e.base_ddx_measured);
  for (std::uint64_t seq = 11; seq < 80; ++seq) e = ramp(seq);
  ASSERT_TRUE(e.rates_valid && e.accelerations_valid);
  EXPECT_NEAR(e.state.dq[0], 0.5, 1e-9);
  // An outage longer than every window: the last estimate is held, not valid, until it refills.
  e = ramp(1000);
  EXPECT_FALSE(e.rates_valid);
  EXPECT_FALSE(e.accelerations_valid);
  EXPECT_NEAR(e.state.dq[0], 0.5, 1e-9);
  for (std::uint64_t seq = 1001; seq < 1100; ++seq) e = ramp(seq);
  EXPECT_TRUE(e.rates_valid && e.accelerations_valid);
  // A non-finite sample is passed through but not fitted.
  m.seq = 1100;
  m.q_rad[1] = NAN;
  e = estimator.update(m);
  EXPECT_TRUE(std::isnan(e.state.q[1]));
  EXPECT_TRUE(e.state.dq.allFinite() && e.ddq_rad_s2.allFinite());
  EXPECT_NEAR(e.state.dq[0], 0.5, 1e-9);
  // Non-finite samples for longer than the rate lag: no extrapolation past the newest sample.
  for (std::uint64_t seq = 1101; seq < 1105; ++seq) {
    m.seq = seq;
    e = estimator.update(m);
  }
  EXPECT_FALSE(e.rates_valid);
  EXPECT_TRUE(e.accelerations_valid);
  // The robot restarted (seq from 1 again): a new start.
  e = ramp(1);
  EXPECT_FALSE(e.rates_valid);
  EXPECT_EQ(e.state.dq, model::Vec3::Zero());
  EXPECT_EQ(e.seq, 1u);
}

TEST(StateEstimator, UpdateDoesNotAllocate) {
  const std::vector<SensorSample>& s = run(SensorMotion::Sines);
  StateEstimator estimator({}, kPeriodS);
  estimator.update(s[0].measured);
  const std::uint64_t before = bench::allocation_count();
  for (std::size_t k = 1; k < 1000; ++k)
    if (k % 13 != 0) estimator.update(s[k].measured);
  EXPECT_EQ(bench::allocation_count() - before, 0u);
  EXPECT_TRUE(estimator.estimate().rates_valid);
}

namespace {
std::string config_error(const std::string& section) {
  try {
    parse_state_estimator_config(config::Node::from_string(section, "device.yaml"));
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(StateEstimatorConfig, DefaultsSectionAndErrorsNameTheKey) {
  const StateEstimatorConfig none = parse_state_estimator_config(config::Node::from_string("gauge: {}", "d.yaml"));
  EXPECT_EQ(none.rate.window_periods, 25);
  EXPECT_EQ(none.acceleration.lag_periods, 15);
  EXPECT_TRUE(none.use_accelerometer);
  const StateEstimatorConfig c = parse_state_estimator_config(config::Node::from_string(
      "estimator: {rate: {window_periods: 11, degree: 2, lag_periods: 5}, acceleration: {lag_periods: 25}, "
      "use_accelerometer: false}",
      "d.yaml"));
  EXPECT_EQ(c.rate.window_periods, 11);
  EXPECT_EQ(c.rate.degree, 2);
  EXPECT_EQ(c.rate.lag_periods, 5);
  EXPECT_EQ(c.acceleration.window_periods, 51);
  EXPECT_EQ(c.acceleration.lag_periods, 25);
  EXPECT_FALSE(c.use_accelerometer);
  EXPECT_EQ(StateEstimator(c, kPeriodS).rate_delay_periods(), 5.0);

  EXPECT_EQ(config_error("estimator: {rate: {window_periods: 3}}"),
            "device.yaml: estimator.rate.window_periods: must be an integer in [5, 255], got 3");
  EXPECT_EQ(config_error("estimator: {rate: {degree: 5}}"),
            "device.yaml: estimator.rate.degree: must be an integer in [1, 4], got 5");
  EXPECT_EQ(config_error("estimator: {acceleration: {degree: 1}}"),
            "device.yaml: estimator.acceleration.degree: must be an integer in [2, 4], got 1");
  EXPECT_EQ(config_error("estimator: {rate: {window_periods: 9, lag_periods: 9}}"),
            "device.yaml: estimator.rate.lag_periods: must be an integer in [0, 8], got 9");
  EXPECT_EQ(config_error("estimator: {rate: {window_periods: 3.5}}"),
            "device.yaml: estimator.rate.window_periods: expected an integer, got '3.5'");
  EXPECT_EQ(config_error("estimator: {acceleration: {window_periods: 10}}"),
            "device.yaml: estimator.acceleration.window_periods: needs lag_periods <= 9 (the default lag is 15)");
  EXPECT_EQ(config_error("estimator: {use_accelerometer: maybe}"),
            "device.yaml: estimator.use_accelerometer: expected true or false, got 'maybe'");
  EXPECT_NE(config_error("estimator: {rates: {}}").find("estimator.rates: unknown key"), std::string::npos);
  EXPECT_EQ(config_error("estimator:\n  rate: {degree: 2}\n  rate: {degree: 3}"),
            "device.yaml: estimator.rate: duplicate key");
}

TEST(StateEstimatorConfig, TheDeviceFileValidatesItsSectionAndTheConstructorItsConfig) {
  const std::string text = test_support::read_file(test_support::source("hw_bridge/device.yaml"));
  const model::Limits& limits = test_support::trep_model().params.limits;
  EXPECT_NO_THROW(parse_device_config(config::Node::from_string(text, "device.yaml"), limits));
  // The file spells out the defaults.
  const StateEstimatorConfig file = load_state_estimator_config(test_support::source("hw_bridge/device.yaml"));
  const StateEstimatorConfig defaults;
  for (const auto& [a, b] : {std::pair{file.rate, defaults.rate}, std::pair{file.acceleration, defaults.acceleration}})
    EXPECT_TRUE(a.window_periods == b.window_periods && a.degree == b.degree && a.lag_periods == b.lag_periods);
  EXPECT_EQ(file.use_accelerometer, defaults.use_accelerometer);
  const std::size_t section = text.find("\nestimator:");
  ASSERT_NE(section, std::string::npos);
  const std::string bad = text.substr(0, section) + "\nestimator: {acceleration: {window_periods: 300}}\n";
  try {
    parse_device_config(config::Node::from_string(bad, "device.yaml"), limits);
    ADD_FAILURE() << "accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "device.yaml: estimator.acceleration.window_periods: must be an integer in [6, 255], got 300");
  }
  StateEstimatorConfig c;
  c.rate.lag_periods = 25;
  EXPECT_THROW(StateEstimator(c, kPeriodS), std::invalid_argument);
  EXPECT_THROW(StateEstimator({}, 0.0), std::invalid_argument);
}
