#pragma once
// Fast DDS 2.9.1 can deadlock deleting a reliable writer whose reader died: the writer's heartbeat
// event races its deinit (eProsima/Fast-DDS#4076, fixed in later releases; seen here after a
// kill -9 of a reader). A program whose work is done, and whose data its readers acknowledged or
// were waited for (bounded), arms this before tearing DDS down: if the teardown is not over within
// `limit`, the process exits with `code` anyway, saying so on stderr.
#include <chrono>

namespace trep {

void exit_if_teardown_hangs(int code, std::chrono::milliseconds limit = std::chrono::milliseconds(3000));

// A process running several components (a composed deployment's container): a component's
// exit_if_teardown_hangs does nothing, since one component's end is not the process's; the
// container bounds the teardown of all of them itself. Call before any component starts.
void leave_teardown_guard_to_container();

}  // namespace trep
