#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include <cstdlib>

// FFTW plans by estimate in every test process and in the CLI processes the tests start, however
// the suite is run (ctest, check-memory.sh's direct runs, valgrind): measured plans may pick other
// codelets from run to run, and the golden and bit-identity tests compare bytes.
int main(int argc, char* argv[]) {
  setenv("FWVR_FFTW_PLANNER", "estimate", 0);
  return Catch::Session().run(argc, argv);
}
