#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include <cstdio>
#include <cstdlib>

#include "test_support.hpp"

// FFTW plans by estimate in every test process and in the CLI processes the tests start, however
// the suite is run (ctest, check-memory.sh's direct runs, valgrind): measured plans may pick other
// codelets from run to run, and the golden and bit-identity tests compare bytes.
int main(int argc, char* argv[]) {
  setenv("FWVR_FFTW_PLANNER", "estimate", 0);
  const int failed = Catch::Session().run(argc, argv);
  // Run outside CTest, skips do not exit (test_support.hpp): list them after the summary, so a
  // green run that left checks out says so.
  const auto& skipped = fwvr::test::skipped_tests();
  if (!skipped.empty()) {
    std::printf("%zu test case(s) SKIPPED, not passed:\n", skipped.size());
    for (const auto& reason : skipped) std::printf("  SKIPPED: %s\n", reason.c_str());
  }
  return failed;
}
