#pragma once
// The per-geometry caches of a renderer (slice-grid resources, FWVR plans) in a long-lived
// process: entries keyed by slice-grid size, each with its byte cost, least recently used
// first out once a new entry would exceed the byte budget. An entry the owner still points
// at (its current view's plan) is never evicted, and the newest entry is always admitted,
// so one request larger than the whole budget still renders (the memory plan, checked
// before allocation, bounds that one). Entries live in list nodes: addresses stay valid
// until the entry itself is evicted.
#include <cstddef>
#include <functional>
#include <list>
#include <utility>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace fwvr::detail {

// After an eviction: gives the freed pages back to the system. glibc keeps freed chunks of
// up to its (growing) mmap threshold in the heap, so without this the resident size of a
// process that evicted a plan would not fall, and the next, differently sized plan would
// add to it rather than reuse it.
inline void release_freed_memory() {
#if defined(__GLIBC__)
  ::malloc_trim(0);
#endif
}

template <class Value>
class BudgetedLru {
 public:
  explicit BudgetedLru(std::size_t budget_bytes) : budget_(budget_bytes) {}

  // The entry for `key`, now the most recently used; nullptr when there is none.
  Value* find(int key) {
    for (auto it = entries_.begin(); it != entries_.end(); ++it)
      if (it->key == key) {
        entries_.splice(entries_.begin(), entries_, it);
        return &entries_.front().value;
      }
    return nullptr;
  }

  // Evicts least recently used entries, skipping those `pinned` holds, until `bytes` more fit
  // the budget (or nothing evictable is left). Returns how many were evicted. Call it before
  // allocating the new entry, so its memory is free for that allocation.
  std::size_t make_room(std::size_t bytes, const std::function<bool(const Value&)>& pinned = {}) {
    std::size_t evicted = 0;
    for (auto it = entries_.end(); it != entries_.begin() && bytes_ + bytes > budget_;) {
      --it;
      if (pinned && pinned(it->value)) continue;
      bytes_ -= it->bytes;
      it = entries_.erase(it);
      ++evicted;
    }
    return evicted;
  }

  // Adds a new entry (the key must not be present) as the most recently used.
  Value& insert(int key, Value value, std::size_t bytes) {
    entries_.push_front(Entry{key, std::move(value), bytes});
    bytes_ += bytes;
    return entries_.front().value;
  }

  std::size_t bytes() const { return bytes_; }  // the cost of the entries held
  std::size_t size() const { return entries_.size(); }
  std::size_t budget() const { return budget_; }
  void set_budget(std::size_t budget_bytes) { budget_ = budget_bytes; }

 private:
  struct Entry {
    int key;
    Value value;
    std::size_t bytes;
  };
  std::list<Entry> entries_;  // most recently used first
  std::size_t bytes_ = 0;
  std::size_t budget_;
};

}  // namespace fwvr::detail
