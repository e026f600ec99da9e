// Refactorings must not change images: the CLI's .npy output for the fixed cases of
// tests/golden/cases.txt against the files recorded before (tests/golden/make_golden.sh).
// On the machine that recorded them (tests/golden/recorded_on.txt: CPU model and OpenCL
// device) every byte must match. Elsewhere another SIMD width may reorder float sums, so
// the images must agree to 1e-5 relative L2 (float32 rounding over a few hundred terms
// is ~1e-6; int16 quantisation is deterministic given the same spectrum).
#include <sys/wait.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "fwvr/io.hpp"
#include "fwvr/metrics.hpp"
#include "test_cli_support.hpp"
#include "test_io_helpers.hpp"

namespace {

const std::string kGolden = std::string(FWVR_SOURCE_DIR) + "/tests/golden/";

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> words(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// The recording machine's CPU model and device line, as make_golden.sh wrote them.
std::string this_machine(const iotest::TempDir& dir) {
  std::string cpu;
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = trim(line.substr(line.find(':') + 1));
      break;
    }
  const std::string out = dir.file("devices.txt"), err = dir.file("devices.err");
  int status = 0;
  waitpid(clitest::spawn_cli({"devices"}, out, err), &status, 0);
  std::istringstream devices(slurp(out));
  std::string line;
  std::getline(devices, line);
  return cpu + "\n" + line + "\n";
}

}  // namespace

TEST_CASE("images are unchanged against the recorded golden cases", "[golden][cli]") {
  iotest::TempDir dir;
  const bool same_machine = slurp(kGolden + "recorded_on.txt") == this_machine(dir);
  INFO("recorded on: " << slurp(kGolden + "recorded_on.txt")
                       << (same_machine ? "(this machine: bytes must match)" : "(another machine: 1e-5)"));
  std::ifstream cases(kGolden + "cases.txt");
  int checked = 0;
  for (std::string line; std::getline(cases, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto bar = line.find('|');
    const std::string name = trim(line.substr(0, bar));
    std::vector<std::string> args{"render"};
    for (auto& w : words(line.substr(bar + 1))) args.push_back(w);
    const std::string out = dir.file(name + ".npy");
    args.push_back("-o");
    args.push_back(out);
    int status = 0;
    waitpid(clitest::spawn_cli(args, dir.file(name + ".log"), dir.file(name + ".err")), &status, 0);
    INFO("case " << name << ": " << slurp(dir.file(name + ".err")));
    REQUIRE(WIFEXITED(status));
    REQUIRE(WEXITSTATUS(status) == 0);
    const std::string got = slurp(out), want = slurp(kGolden + name + ".npy");
    if (same_machine) {
      CHECK(got == want);
    } else {
      const double e = fwvr::rel_l2(fwvr::read_npy_image(out), fwvr::read_npy_image(kGolden + name + ".npy"));
      INFO("rel L2 " << e);
      CHECK(e <= 1e-5);
    }
    ++checked;
  }
  CHECK(checked == 20);
}
