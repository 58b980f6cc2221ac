#pragma once
// A client's outgoing messages: at most `capacity`; a push into a full queue drops the oldest
// and counts it, so the producer (a DDS callback) never waits for a slow socket. Not locked:
// the owner holds its lock around it.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <stdexcept>
#include <utility>

namespace trep::live_view {

template <class T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : capacity_(capacity) {
    if (capacity == 0) throw std::invalid_argument("a bounded queue needs a capacity of at least 1");
  }
  // Returns true if the oldest item was dropped to make room.
  bool push(T item) {
    const bool full = items_.size() >= capacity_;
    if (full) {
      items_.pop_front();
      ++dropped_;
    }
    items_.push_back(std::move(item));
    return full;
  }
  bool empty() const { return items_.empty(); }
  std::size_t size() const { return items_.size(); }
  std::size_t capacity() const { return capacity_; }
  T pop() {
    T item = std::move(items_.front());
    items_.pop_front();
    return item;
  }
  std::uint64_t dropped() const { return dropped_; }

 private:
  std::size_t capacity_;
  std::deque<T> items_;
  std::uint64_t dropped_ = 0;
};

}  // namespace trep::live_view
