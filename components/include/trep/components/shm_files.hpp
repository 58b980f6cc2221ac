#pragma once
// The shared-memory files Fast DDS leaves in /dev/shm. A participant's segment fastrtps_<id> has a
// lock file fastrtps_<id>_el that its process holds (flock) while it lives; a port
// fastrtps_port<N> has fastrtps_port<N>_el, held by its listener, and sem.fastrtps_port<N>_mutex.
// A kill -9 leaves them all behind (8 MiB a segment with our QoS): the launcher removes those of
// its own processes once they are gone.
#include <sys/types.h>

#include <set>
#include <string>
#include <vector>

namespace trep {

// True if nobody holds the lock file (flock): its owner is gone. A missing lock file counts as free.
bool lock_is_free(const std::string& lock_file);

// Paths of the SHM port files of `domain` (ports 7400 + 250 d ... + 249) and their semaphores.
std::vector<std::string> shm_port_files(int domain);

// Names (fastrtps_<id>) of the segments whose lock a process of `pids` holds now (/proc/locks).
std::set<std::string> shm_segments_of(const std::set<pid_t>& pids);

// Removes each segment of `segments` whose owner is gone (its lock is free), with its lock file;
// returns how many files were removed. A segment still in use is left alone.
std::size_t remove_dead_segments(const std::set<std::string>& segments);

// Removes, machine-wide, every participant segment whose owner is gone: its lock is free, no
// process has it or its lock mapped or open, and the lock is older than two seconds. Unlike
// `fastdds shm clean`, it never takes the segment of a participant being created (its lock file
// exists a moment before it is locked), so it is safe while other graphs run. Returns how many
// files were removed.
std::size_t remove_zombie_segments();

// Removes the port files of `domain` once no process listens on any of them (a live participant
// may still have a dead port mapped); a port made less than a second ago is left alone. Returns
// how many files were removed.
std::size_t remove_dead_ports(int domain);

// Names of the SHM ports this process has mapped although their file was removed: Fast DDS's port
// watchdog marked the port broken (a listener seemed frozen for its healthy-check time) and a later
// participant replaced it, so what goes through the old mapping is lost. Empty when all is well.
std::vector<std::string> replaced_ports_mapped_here();
// "" or a sentence for a discovery timeout's message that names those ports.
std::string replaced_ports_note();

}  // namespace trep
