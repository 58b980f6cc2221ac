#pragma once
// trep_live_view: the running graph in Foxglove's app, live. It reads every topic of the catalog
// passively (best-effort streams, latched topics as their catalog profile: no writer ever waits
// for it) with the raw pass-through type, and forwards each sample's CDR bytes through a Foxglove
// WebSocket server (server.hpp) on channels with the IDL text the MCAP logger embeds as schema.
#include "trep/components/dds.hpp"
#include "trep/live_view/server.hpp"

namespace trep::live_view {

// Serves until Shutdown is requested; reports on trep/lifecycle as trep_live_view. Throws
// std::runtime_error if the server cannot listen (before any DDS starts).
int run_live_view(const ServerOptions& options, const dds::DdsOptions& dds_options);

}  // namespace trep::live_view
