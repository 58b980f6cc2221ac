#include "trep/components/command_line.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace trep {

std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv, const std::string& name) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ExtrasError& e) {
    // CLI11 lists the extras backwards ("nan --duration"): name the first one as given.
    const std::vector<std::string> extras = app.remaining(true);
    const std::string first = extras.empty() ? "" : extras.front();
    if (first.rfind("-", 0) == 0)
      std::fprintf(stderr, "%s: error: %s: not an option of %s (see --help)\n", name.c_str(), first.c_str(), name.c_str());
    else
      std::fprintf(stderr, "%s: error: unexpected argument '%s' (see --help)\n", name.c_str(), first.c_str());
    return 2;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
    return 2;
  }
}

namespace {

std::string with_unit(const std::string& range, const std::string& unit) {
  return unit.empty() ? range : range + " " + unit;
}

CLI::Validator finite_check(double min, double max, bool min_open, const std::string& unit) {
  const std::string range = with_unit(fmt::format("{}{:g}, {:g}]", min_open ? "(" : "[", min, max), unit);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        const char* begin = text.c_str();
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(begin, &end);
        const bool parsed = end != begin && *end == '\0' && errno != ERANGE && std::isfinite(v);
        const bool inside = parsed && (min_open ? v > min : v >= min) && v <= max;
        if (inside) return "";
        return fmt::format("expected a finite number in {}, got {}", range, text);
      },
      "in " + range);
}

}  // namespace

CLI::Validator finite_in(double min, double max, const std::string& unit) { return finite_check(min, max, false, unit); }

CLI::Validator positive_up_to(double max, const std::string& unit) { return finite_check(0.0, max, true, unit); }

CLI::Validator integer_in(long min, long max) {
  const std::string range = fmt::format("{}..{}", min, max);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        const char* begin = text.c_str();
        char* end = nullptr;
        errno = 0;
        const long v = std::strtol(begin, &end, 10);
        if (end != begin && *end == '\0' && errno != ERANGE && v >= min && v <= max) return "";
        return fmt::format("expected an integer in {}, got {}", range, text);
      },
      "in " + range);
}

std::string ip_address_problem(const std::string& address) {
  in6_addr parsed{};
  if (inet_pton(AF_INET, address.c_str(), &parsed) == 1 || inet_pton(AF_INET6, address.c_str(), &parsed) == 1) return "";
  return "expected an IPv4 or IPv6 address (e.g. 127.0.0.1), got '" + address + "'";
}

bool is_ipv4_address(const std::string& address) {
  in_addr parsed{};
  return inet_pton(AF_INET, address.c_str(), &parsed) == 1;
}

}  // namespace trep
