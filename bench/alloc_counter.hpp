#pragma once
// Heap allocations made through global operator new since program start (all threads).
// alloc_counter.cpp replaces the global operators for the trep_bench binary only.
#include <cstdint>

namespace trep::bench {
std::uint64_t allocation_count();
}  // namespace trep::bench
