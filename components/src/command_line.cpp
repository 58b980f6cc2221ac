#include "trep/components/command_line.hpp"

#include <cstdio>

namespace trep {

std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv, const std::string& name) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
    return 2;
  }
}

}  // namespace trep
