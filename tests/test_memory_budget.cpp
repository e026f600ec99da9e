// The plan's memory budget (SpectrumOptions::max_memory, --max-memory): sizes parsed, the plan
// fits the budget and names what it gave up, an impossible budget is one clear error.
#include <catch2/catch.hpp>

#include <cstdint>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "fwvr/accuracy.hpp"
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "fwvr/render.hpp"
#include "test_cli_support.hpp"
#include "test_io_helpers.hpp"
#include "test_support.hpp"

using namespace fwvr;

namespace {

constexpr std::size_t MiB = std::size_t(1) << 20;

SpectrumOptions planned(double views, std::size_t budget) {
  SpectrumOptions o;
  o.tolerance = 1e-3;
  o.plan_kernel = o.plan_pad = true;
  o.expected_views = views;
  o.max_memory = budget;
  return o;
}

const std::string kCthead = "ct_head_cthead_stanford_256x256x113_uint16le.nhdr";

}  // namespace

TEST_CASE("memory sizes: binary units, bytes, and one clear usage error", "[memory]") {
  CHECK(parse_memory_size("300M") == 300 * MiB);
  CHECK(parse_memory_size("2G") == 2048 * MiB);
  CHECK(parse_memory_size("2g") == 2048 * MiB);
  CHECK(parse_memory_size("1.5GiB") == 1536 * MiB);
  CHECK(parse_memory_size("512k") == 512 * 1024);
  CHECK(parse_memory_size("512KB") == 512 * 1024);
  CHECK(parse_memory_size("1000000") == 1000000);
  CHECK(parse_memory_size("64 MiB") == 64 * MiB);
  CHECK(parse_memory_size("1T") == (std::size_t(1) << 40));
  for (const char* bad : {"", "M", "abc", "0", "-5M", "5X", "1e3", "1.2.3M", "3MM", "2^70", "2000000000T"}) {
    INFO(bad);
    try {
      parse_memory_size(bad);
      FAIL("accepted");
    } catch (const Error& e) {
      CHECK(e.kind() == ErrorKind::Usage);
      CHECK(std::string(e.what()).find("SpectrumOptions::max_memory") != std::string::npos);
    }
  }
}

TEST_CASE("the planner keeps within the budget and names what it gave up", "[memory][tolerance]") {
  const Volume v = test::phantom_volume("phantom:gaussians:48");
  const DeviceInfo& device = test::device().info();
  // Many views: preprocessing is amortised, so the planner pays for padding.
  const AccuracyPlan free = plan_accuracy(v, planned(500, std::numeric_limits<std::size_t>::max()), {}, device);
  REQUIRE(free.problem.empty());
  REQUIRE(free.meets);
  CHECK_FALSE(free.limited_by_budget);
  CHECK(free.budget_note.empty());
  const std::size_t need = free.memory.need();
  REQUIRE(need > 4 * MiB);

  // One byte less than the unbudgeted need: another setting, within the budget, still meeting
  // the tolerance, predicted no faster (the unbudgeted one was the cheapest).
  const AccuracyPlan tight = plan_accuracy(v, planned(500, need - 1), {}, device);
  REQUIRE(tight.problem.empty());
  CHECK(tight.meets);
  CHECK(tight.memory.budget == need - 1);
  CHECK(tight.memory.budget_given);
  CHECK(tight.memory.need() <= need - 1);
  CHECK(tight.cost_ms >= free.cost_ms);
  CHECK(tight.limited_by_budget);
  CHECK(tight.gave_up_bytes == need);
  CHECK(tight.gave_up_cost_ms == Approx(free.cost_ms));
  CHECK(tight.gave_up.find(spectrum_kernel_name(free.options.kernel)) == 0);
  INFO(tight.budget_note);
  CHECK(tight.budget_note.find("SpectrumOptions::max_memory") == 0);
  CHECK(tight.budget_note.find("instead of " + tight.gave_up) != std::string::npos);
  // The renderer built from the plan keeps its memory check: its setting fits the budget.
  CHECK_NOTHROW(plan_memory(v, tight.options, {}, device).problem.empty());
  CHECK(plan_memory(v, tight.options, {}, device).problem.empty());

  // A budget above the need changes nothing.
  const AccuracyPlan roomy = plan_accuracy(v, planned(500, need), {}, device);
  CHECK(roomy.options.kernel == free.options.kernel);
  CHECK(roomy.options.pad_axes == free.options.pad_axes);
  CHECK_FALSE(roomy.limited_by_budget);
}

TEST_CASE("an impossible budget is one Error(Data) naming the need and the budget", "[memory]") {
  const Volume v = test::phantom_volume("phantom:gaussians:48");
  const DeviceInfo& device = test::device().info();
  const AccuracyPlan p = plan_accuracy(v, planned(500, MiB), {}, device);
  CHECK(p.problem_kind == ErrorKind::Data);
  INFO(p.problem);
  CHECK(p.problem.find("SpectrumOptions::max_memory 1 MiB") != std::string::npos);
  CHECK(p.problem.find("the plan needs") != std::string::npos);
  CHECK(p.problem.find('\n') == std::string::npos);
  try {
    resolve_spectrum_options(v, planned(500, MiB), device);
    FAIL("accepted");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Data);
  }
  // A fixed setting beyond the budget: the renderer refuses it before allocating.
  SpectrumOptions fixed;
  fixed.max_memory = MiB;
  try {
    FvrRenderer r(test::device(), v, fixed);
    FAIL("built");
  } catch (const Error& e) {
    CHECK(e.kind() == ErrorKind::Data);
    CHECK(std::string(e.what()).find("SpectrumOptions::max_memory") != std::string::npos);
  }
}

TEST_CASE("the default budget is half of the available host memory", "[memory]") {
  const Volume v = test::phantom_volume("phantom:gaussians:32");
  const MemoryPlan p = plan_memory(v, {}, {}, test::device().info());
  CHECK_FALSE(p.budget_given);
  // The plan read MemAvailable itself; half of it, to the byte up to its own rounding.
  CHECK(double(p.budget) == Approx(kDefaultMemoryFraction * double(p.host_ram)).epsilon(1e-9));
  CHECK(p.problem.empty());
}

TEST_CASE("CLI: --max-memory 300M plans the CThead for 500 views within it and says so", "[memory][cli][realdata]") {
  if (!test::have_data()) FWVR_SKIP(test::no_data_reason());
  iotest::TempDir tmp;
  const std::string volume = test::data_file(kCthead.c_str());
  // Planned as for 500 views (one rendered): the plan a 500-view run makes.
  const auto r = clitest::run_cli({"render", volume, "--theta", "90", "--phi", "90", "--plan-views", "500",
                                   "--whole-spectrum", "--max-memory", "300M", "--json", "-o", tmp.file("a.npy")});
  INFO(r.describe());
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  const auto& mb = j["accuracy_plan"]["memory_budget"];
  CHECK(mb["budget_bytes"].get<std::size_t>() == 300 * MiB);
  CHECK(mb["need_bytes"].get<std::size_t>() <= 300 * MiB);
  CHECK(mb["limited_by_budget"].get<bool>());
  CHECK(mb["gave_up_bytes"].get<std::size_t>() > 300 * MiB);
  CHECK(j["accuracy_plan"]["meets"].get<bool>());
  // The process itself stayed within the budget (the plan's need plus the runtime's own, e.g.
  // PoCL's: measured 212 MiB peak for a 127 MiB plan). Not under AddressSanitizer, whose shadow
  // memory and quarantine the budget does not plan for (measured 563 MiB peak there).
#if !defined(__SANITIZE_ADDRESS__)
  CHECK(j["memory"]["peak_rss_bytes"].get<std::size_t>() <= 300 * MiB);
#endif
  // One line on stderr, in the CLI's terms.
  CHECK(r.err.rfind("fwvr: --max-memory 300 MiB: planned ", 0) == 0);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(r.err.find("instead of " + mb["gave_up"].get<std::string>()) != std::string::npos);

  // An impossible budget: exit 3, one line naming --max-memory; a malformed one: exit 2.
  const auto tiny = clitest::run_cli({"render", volume, "--theta", "90", "--phi", "90", "--plan-views", "500",
                                      "--max-memory", "1M", "-o", tmp.file("b.npy")});
  INFO(tiny.describe());
  CHECK(tiny.code == 3);
  CHECK(tiny.err.find("--max-memory 1 MiB") != std::string::npos);
  CHECK(std::count(tiny.err.begin(), tiny.err.end(), '\n') == 1);
  CHECK_FALSE(std::filesystem::exists(tmp.file("b.npy")));
  const auto bad = clitest::run_cli(
      {"render", volume, "--theta", "90", "--phi", "90", "--max-memory", "lots", "-o", tmp.file("c.npy")});
  CHECK(bad.code == 2);
  CHECK(bad.err.find("--max-memory 'lots'") != std::string::npos);
}
