// `fwvr demo`: where its CT head comes from (docs/data.md). --data PATH, else FWVR_DATA_DIR,
// else ../shared/data when present; a path named by either must exist (exit 3, one line, no
// output directory made), a file is rendered as one head (PNGs named by its stem), a directory
// without the known heads renders the phantoms and says where to get a head.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fwvr/io.hpp"
#include "fwvr/phantom.hpp"
#include "test_cli_support.hpp"
#include "test_io_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using iotest::TempDir;

struct Run {
  int code = -1;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// The CLI with `args`, FWVR_DATA_DIR set to `data_env` for the child (unset when empty).
Run demo(const std::vector<std::string>& args, const std::string& data_env = "") {
  TempDir capture;
  if (data_env.empty())
    unsetenv("FWVR_DATA_DIR");
  else
    setenv("FWVR_DATA_DIR", data_env.c_str(), 1);
  const pid_t pid = clitest::spawn_cli(args, capture.file("out"), capture.file("err"));
  unsetenv("FWVR_DATA_DIR");
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  Run r;
  if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
  r.out = slurp(capture.file("out"));
  r.err = slurp(capture.file("err"));
  return r;
}

std::vector<std::string> pngs(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// A small "CT head": the 24³ Gaussian phantom as an NRRD file.
std::string small_head(const TempDir& dir) {
  fwvr::Phantom phantom;
  fwvr::Volume volume;
  REQUIRE(fwvr::parse_phantom_spec("phantom:gaussians:24", phantom, volume));
  const std::string path = dir.file("smallhead.nrrd");
  fwvr::write_nrrd(path, volume);
  return path;
}

}  // namespace

TEST_CASE("demo: a --data or FWVR_DATA_DIR path that does not exist fails at once", "[cli][demo]") {
  TempDir dir;
  const std::string missing = dir.file("no-such-dir"), out = dir.file("out");
  for (bool by_env : {false, true}) {
    INFO((by_env ? "FWVR_DATA_DIR" : "--data"));
    Run r = by_env ? demo({"demo", "-o", out}, missing) : demo({"demo", "-o", out, "--data", missing});
    INFO(r.out << r.err);
    CHECK(r.code == 3);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.err.find(missing) != std::string::npos);
    CHECK(r.err.find(by_env ? "FWVR_DATA_DIR" : "--data") != std::string::npos);
    CHECK_FALSE(fs::exists(out));  // nothing rendered, no directory made
  }
}

TEST_CASE("demo: a volume file in FWVR_DATA_DIR is rendered as the CT head beside the phantoms", "[cli][demo]") {
  TempDir dir;
  const std::string head = small_head(dir), out = dir.file("out");
  Run r = demo({"demo", "-o", out}, head);
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  const auto names = pngs(out);
  for (const char* view : {"t090_p000", "t090_p090", "t000_p000", "t060_p030"}) {
    INFO(view);
    CHECK(std::count(names.begin(), names.end(), std::string("smallhead_") + view + ".png") == 1);
    CHECK(std::count(names.begin(), names.end(), std::string("gaussians_") + view + ".png") == 1);
  }
  CHECK(r.out.find("docs/data.md") == std::string::npos);  // a head was found: no hint
}

TEST_CASE("demo: a data directory without a CT head renders the phantoms and says where to get one", "[cli][demo]") {
  TempDir dir;
  fs::create_directory(dir.file("empty"));
  const std::string out = dir.file("out");
  Run r = demo({"demo", "-o", out, "--data", dir.file("empty")}, dir.file("ignored: --data wins"));
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  const auto names = pngs(out);
  CHECK(names.size() == 8);  // two phantoms at four views
  CHECK(std::all_of(names.begin(), names.end(), [](const std::string& n) {
    return n.rfind("gaussians_", 0) == 0 || n.rfind("shepp-logan_", 0) == 0;
  }));
  CHECK(r.out.find("no CT head in " + dir.file("empty")) != std::string::npos);
  CHECK(r.out.find("docs/data.md") != std::string::npos);
  CHECK(r.out.find("FWVR_DATA_DIR") != std::string::npos);
}
