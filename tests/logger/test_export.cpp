// trep-log export decodes a log as the log's own IDL (its schemas) defines the types: a log recorded
// under another version of the IDL exports the values it recorded, which this build's types misread.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <sstream>
#include <string>
#include <vector>

#include "../support/later_idl.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/inspect/decode.hpp"
#include "trep/inspect/idl_types.hpp"
#include "trep/logger/export.hpp"
#include "trep/logger/mcap.hpp"

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == ',' && !quoted) {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  cells.push_back(cell);
  return cells;
}

std::vector<std::uint8_t> later_state(int k) {
  return trep::inspect::encode_yaml(
      trep::inspect::type_from_idl(trep::test_support::kLaterPlantStateIdl, "trep::PlantState"),
      fmt::format("{{seq: {}, stamp_s: {:.17g}, base_offset_m: -7.5, q: [{:.17g}, -0.0, 1e-300], base_x_m: 0.0018123456789012345, "
                  "source: PLANT_HARDWARE, note: 'v2, \"quoted\"'}}",
                  k, 0.1 * k + 0.2, 1.0 / 3.0 * k));
}

// Three states of the later IDL, on a channel whose schema carries `idl` (or on one without a schema).
std::string write_log(const trep::TempDir& dir, bool with_schema, const std::string& idl) {
  const std::string path = dir.file("later.mcap");
  trep::mcap::Writer writer(path, {});
  const std::uint16_t schema = writer.add_schema("trep::PlantState", "omgidl", idl);
  const std::uint16_t channel = writer.add_channel(with_schema ? schema : 0, "trep/plant/state", "cdr",
                                                   {{"dds_type", "trep::PlantState"}});
  for (int k = 0; k < 3; ++k) {
    const auto bytes = later_state(k);
    writer.write(channel, static_cast<std::uint32_t>(k), 100 + k, 100 + k, bytes.data(), bytes.size());
  }
  writer.close();
  return path;
}

std::string export_error(const std::string& path) {
  std::ostringstream csv;
  try {
    trep::logger::export_csv(path, "trep/plant/state", csv);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Export, ALogOfAnotherIdlExportsTheValuesItRecorded) {
  trep::TempDir dir;
  const std::string path = write_log(dir, true, trep::test_support::kLaterPlantStateIdl);
  std::ostringstream csv;
  trep::logger::export_csv(path, "trep/plant/state", csv);
  std::istringstream lines(csv.str());
  std::string header, row;
  std::getline(lines, header);
  EXPECT_EQ(header,
            "log_time_ns,stamp_s,seq,base_offset_m,q[0],q[1],q[2],dq[0],dq[1],dq[2],base_x_m,base_dx_m_s,base_ddx_m_s2,"
            "ddq[0],ddq[1],ddq[2],tau_applied[0],tau_applied[1],tau_applied[2],torque_limited,late_commands,source,"
            "safe_stop,note");
  std::vector<std::vector<std::string>> rows;
  while (std::getline(lines, row)) rows.push_back(split(row));
  ASSERT_EQ(rows.size(), 3u);
  const std::vector<std::string>& r = rows[1];
  ASSERT_EQ(r.size(), 24u);
  EXPECT_EQ(r[0], "101");
  EXPECT_EQ(r[1], "0.30000000000000004");
  EXPECT_EQ(r[2], "1");
  EXPECT_EQ(r[3], "-7.5");
  EXPECT_EQ(r[4], fmt::format("{:.17g}", 1.0 / 3.0));
  EXPECT_EQ(r[5], "-0") << "the sign of a zero in an array survives";
  EXPECT_EQ(r[6], fmt::format("{:.17g}", 1e-300));
  EXPECT_EQ(r[10], fmt::format("{:.17g}", 0.0018123456789012345));
  EXPECT_EQ(std::stod(r[10]), 0.0018123456789012345) << "17 digits read back as the same double";
  EXPECT_EQ(r[21], "PLANT_HARDWARE");
  EXPECT_EQ(r[23], "\"v2, \"\"quoted\"\"\"");

  // What export did before: this build's compiled types read those bytes wrong.
  const trep::inspect::DynamicDecoder compiled("trep::PlantState");
  std::vector<trep::inspect::Field> fields;
  const auto bytes = later_state(1);
  bool misread = true;
  try {
    compiled.decode(bytes.data(), bytes.size(), fields);
    for (const auto& f : fields)
      if (f.name == "stamp_s") misread = f.text != "0.30000000000000004";
  } catch (const std::runtime_error&) {
    misread = true;  // or refused them
  }
  EXPECT_TRUE(misread);
}

TEST(Export, ALogWhoseIdlCannotDecodeTheTopicIsAOneLineError) {
  trep::TempDir dir;
  const std::string no_type = write_log(dir, true, "module trep { struct Other { double x; }; };");
  EXPECT_EQ(export_error(no_type), no_type + ": trep/plant/state: the log's IDL for trep::PlantState: IDL: no type trep::PlantState");
  const std::string bad = write_log(dir, true, "module trep { struct PlantState { double x };");
  const std::string error = export_error(bad);
  EXPECT_EQ(error.rfind(bad + ": trep/plant/state: the log's IDL for trep::PlantState: IDL line 1:", 0), 0u) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  const std::string no_schema = write_log(dir, false, trep::test_support::kLaterPlantStateIdl);
  EXPECT_EQ(export_error(no_schema), no_schema + ": trep/plant/state: the log has no schema for this topic");
}
