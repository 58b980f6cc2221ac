#pragma once
namespace trep::idl {
// The text of idl/trep.idl, as built (the MCAP schema data of every trep topic).
const char* idl_text();
}  // namespace trep::idl
