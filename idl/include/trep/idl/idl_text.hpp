#pragma once
#include <string>

namespace trep::idl {
// The text of idl/trep.idl, as built (the MCAP schema data of every trep topic).
const char* idl_text();
// Foxglove's scene schemas (idl/foxglove/*.idl) as one self-contained text, in dependency order and
// without their #include lines: the schema data of foxglove::SceneUpdate (Foxglove's omgidl parser
// reads one text and resolves no #include).
const char* foxglove_idl_text();
// The IDL text that defines `type_name` (scoped): foxglove_idl_text() for foxglove::..., else idl_text().
const char* schema_text(const std::string& type_name);
}  // namespace trep::idl
