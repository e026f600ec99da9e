// The byte-budgeted LRU cache of per-slice-grid plans (host/render/budgeted_lru.hpp): least
// recently used out first, pinned entries kept, addresses stable, the newest always admitted.
#include <catch2/catch.hpp>

#include <string>

#include "render/budgeted_lru.hpp"

using fwvr::detail::BudgetedLru;

TEST_CASE("budgeted LRU: evicts least recently used first and keeps what is pinned", "[cache]") {
  BudgetedLru<std::string> cache(100);
  auto add = [&](int key, std::size_t bytes, const std::string* pinned = nullptr) {
    cache.make_room(bytes, [pinned](const std::string& v) { return &v == pinned; });
    return &cache.insert(key, "plan " + std::to_string(key), bytes);
  };
  const std::string* a = add(1, 40);
  add(2, 40);
  CHECK(cache.bytes() == 80);
  REQUIRE(cache.find(1) == a);  // touched: 2 is now the least recently used; the address is stable
  add(3, 40);                   // 120 > 100: evicts 2, not 1
  CHECK(cache.find(2) == nullptr);
  CHECK(cache.find(1) == a);
  CHECK(cache.find(3) != nullptr);
  CHECK(cache.bytes() == 80);
  // 1 is pinned (the current view's plan) although 3 was used later: 3 goes, then nothing else can.
  cache.find(3);
  const std::string* big = add(4, 90, a);
  CHECK(cache.find(3) == nullptr);
  CHECK(cache.find(1) == a);
  CHECK(*a == "plan 1");
  // Over budget with the pinned entry and the newest one: both are kept (the memory plan
  // bounds a single entry), and the next entry evicts the unpinned one.
  CHECK(cache.bytes() == 130);
  REQUIRE(cache.find(4) == big);
  CHECK(cache.make_room(10, [a](const std::string& v) { return &v == a; }) == 1);
  CHECK(cache.find(4) == nullptr);
  CHECK(cache.size() == 1);
  CHECK(cache.bytes() == 40);
  cache.set_budget(0);
  CHECK(cache.make_room(0) == 1);  // nothing pinned: everything may go
  CHECK(cache.size() == 0);
  CHECK(cache.bytes() == 0);
}
