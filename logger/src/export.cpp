#include "trep/logger/export.hpp"

#include <fmt/format.h>

#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <vector>

#include "trep/inspect/decode.hpp"
#include "trep/logger/mcap.hpp"
#include "trep/logger/recorded_types.hpp"

namespace trep::logger {

using inspect::DynamicDecoder;
using inspect::Field;

void export_csv(const std::string& path, const std::string& topic, std::ostream& out) {
  // Two passes: the columns first (sequences may grow), then the rows.
  std::vector<std::pair<std::uint64_t, std::vector<Field>>> rows;
  RecordedTypes types;
  std::map<std::uint16_t, std::unique_ptr<DynamicDecoder>> decoders;  // by channel
  std::set<std::string> topics;
  const mcap::FileInfo info = mcap::read_file(
      path, [&](const mcap::Schema& s) { types.add(s); },
      [&](const mcap::Channel& c, const mcap::Message& m) {
        topics.insert(c.topic);
        if (c.topic != topic) return;
        std::unique_ptr<DynamicDecoder>& decoder = decoders[c.id];
        try {
          if (!decoder) decoder = std::make_unique<DynamicDecoder>(types.type_of(c));
          rows.emplace_back(m.log_time_ns, std::vector<Field>{});
          decoder->decode(m.data.data(), m.data.size(), rows.back().second);
        } catch (const std::exception& e) {
          throw std::runtime_error(fmt::format("{}: {}", path, e.what()));
        }
      });
  if (topics.count(topic) == 0) {
    std::string list;
    for (const mcap::Channel& c : info.channels) list += (list.empty() ? "" : ", ") + c.topic;
    throw std::invalid_argument(fmt::format("{}: no topic '{}' (topics: {})", path, topic, list.empty() ? "none" : list));
  }
  std::vector<std::string> columns;
  std::set<std::string> known;
  for (const auto& row : rows)
    for (const Field& f : row.second)
      if (known.insert(f.name).second) columns.push_back(f.name);
  out << "log_time_ns";
  for (const std::string& c : columns) out << ',' << c;
  out << '\n';
  for (const auto& [log_time, fields] : rows) {
    std::map<std::string, const std::string*> by_name;
    for (const Field& f : fields) by_name[f.name] = &f.text;
    out << log_time;
    for (const std::string& c : columns) {
      out << ',';
      const auto it = by_name.find(c);
      if (it == by_name.end()) continue;
      const std::string& text = *it->second;
      if (text.find_first_of(",\"\n") != std::string::npos) {
        out << '"';
        for (char ch : text) out << (ch == '"' ? std::string("\"\"") : std::string(1, ch));
        out << '"';
      } else {
        out << text;
      }
    }
    out << '\n';
  }
}

}  // namespace trep::logger
