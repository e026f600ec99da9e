#include "bench_support.hpp"

#include <CLI/CLI.hpp>
#include <omp.h>
#include <sys/utsname.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "fwvr/error.hpp"

namespace fwvr::bench {

Stats stats_of(std::vector<double> sample) {
  Stats s;
  s.count = sample.size();
  if (sample.empty()) return s;
  std::sort(sample.begin(), sample.end());
  auto at = [&](double q) {  // linear interpolation between order statistics
    double pos = q * double(sample.size() - 1);
    auto lo = static_cast<std::size_t>(std::floor(pos));
    std::size_t hi = std::min(lo + 1, sample.size() - 1);
    return sample[lo] + (pos - double(lo)) * (sample[hi] - sample[lo]);
  };
  s.median = at(0.5);
  s.p90 = at(0.9);
  s.min = sample.front();
  s.max = sample.back();
  return s;
}

nlohmann::json to_json(const Stats& s) {
  return {{"median", s.median}, {"min", s.min}, {"p90", s.p90}, {"max", s.max}, {"n", s.count}};
}

namespace {

std::string trim(const std::string& s) {
  auto b = s.find_first_not_of(" \t");
  auto e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

// Value of the first "key : value" line of a /proc file, or "".
std::string proc_field(const char* file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    auto colon = line.find(':');
    if (colon != std::string::npos && trim(line.substr(0, colon)) == key) return trim(line.substr(colon + 1));
  }
  return "";
}

int count_proc_lines(const char* file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    auto colon = line.find(':');
    if (colon != std::string::npos && trim(line.substr(0, colon)) == key) ++n;
  }
  return n;
}

}  // namespace

nlohmann::json machine_facts() {
  nlohmann::json m;
  m["cpu_model"] = proc_field("/proc/cpuinfo", "model name");
  m["logical_cores"] = count_proc_lines("/proc/cpuinfo", "processor");
  m["hardware_concurrency"] = std::thread::hardware_concurrency();
  m["omp_max_threads"] = omp_get_max_threads();
  std::string mem = proc_field("/proc/meminfo", "MemTotal");  // "23456789 kB"
  double kb = mem.empty() ? 0.0 : std::stod(mem);
  m["ram_gib"] = std::round(kb / (1024.0 * 1024.0) * 10.0) / 10.0;
  utsname u{};
  if (uname(&u) == 0) m["kernel"] = std::string(u.sysname) + " " + u.release + " " + u.machine;
  std::string flags = proc_field("/proc/cpuinfo", "flags");
  m["avx512f"] = flags.find("avx512f") != std::string::npos;
  m["avx2"] = flags.find("avx2") != std::string::npos;
  return m;
}

std::array<double, 3> load_average() {
  std::array<double, 3> l{0, 0, 0};
  std::ifstream in("/proc/loadavg");
  in >> l[0] >> l[1] >> l[2];
  return l;
}

std::vector<View> spiral_views(int n) {
  constexpr double kPi = 3.14159265358979323846;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  std::vector<View> views;
  for (int i = 0; i < n; ++i) {
    double z = 1.0 - 2.0 * (i + 0.5) / n;
    double phi = std::fmod(golden * i, 2.0 * kPi);
    views.push_back(View{std::acos(std::clamp(z, -1.0, 1.0)), phi});
  }
  return views;
}

Volume downsample2(const Volume& v) {
  Volume d;
  for (int a = 0; a < 3; ++a) {
    d.dims[a] = v.dims[a] / 2;
    d.spacing[a] = v.spacing[a] * 2.0;
    if (d.dims[a] < 2) fail(ErrorKind::Data, v.source + ": too small to downsample by 2");
  }
  d.source = v.source + " (2x2x2 block mean)";
  d.voxels.assign(d.count(), 0.0f);
#pragma omp parallel for schedule(static)
  for (long k = 0; k < long(d.dims[2]); ++k)
    for (std::size_t j = 0; j < d.dims[1]; ++j)
      for (std::size_t i = 0; i < d.dims[0]; ++i) {
        double sum = 0;
        for (std::size_t c = 0; c < 2; ++c)
          for (std::size_t b = 0; b < 2; ++b)
            for (std::size_t a = 0; a < 2; ++a) sum += v.at(2 * i + a, 2 * j + b, 2 * std::size_t(k) + c);
        d.at(i, j, std::size_t(k)) = static_cast<float>(sum / 8.0);
      }
  return d;
}

double fft_flops(double n_points) { return n_points > 1 ? 5.0 * n_points * std::log2(n_points) : 0.0; }

nlohmann::json limits_json(const MachineLimits& l) {
  return {{"source", "shared/notes/measured-facts.md (reference machine, not this run)"},
          {"triad_gbs", l.triad_gbs},
          {"fp32_gflops", l.fp32_gflops},
          {"fftw_c2c_640x640_ms", l.fftw_c2c_640sq_ms},
          {"fftw_r2c_320cube_ms", l.fftw_r2c_320cube_ms}};
}

void write_text_file(const std::string& path, const std::string& text) {
  std::filesystem::path p(path);
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) fail(ErrorKind::Other, tmp + ": cannot write");
  }
  std::filesystem::rename(tmp, p);
}

void splice_report_section(const std::string& path, const std::string& name, const std::string& body) {
  const std::string begin = "<!-- " + name + ":begin -->", end = "<!-- " + name + ":end -->";
  std::string text;
  if (std::ifstream in(path); in) {
    std::ostringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  if (text.empty())
    text = "# fwvr benchmark report\n\n"
           "Each section below is written by one generator between `<!-- name:begin -->` and\n"
           "`<!-- name:end -->` markers; rerunning a generator replaces only its own section, so\n"
           "sections can be appended independently (wavelets, view interpolation, Pareto charts, ...).\n\n";
  std::string block = begin + "\n" + body + (body.empty() || body.back() == '\n' ? "" : "\n") + end;
  auto b = text.find(begin);
  auto e = b == std::string::npos ? std::string::npos : text.find(end, b);
  if (b != std::string::npos && e != std::string::npos) {
    text.replace(b, e + end.size() - b, block);
  } else {
    if (!text.empty() && text.back() != '\n') text += "\n";
    text += "\n" + block + "\n";
  }
  write_text_file(path, text);
}

std::string source_revision(const std::string& source_dir) {
  std::string cmd = "git -C '" + source_dir + "' rev-parse --short HEAD 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return "";
  char buf[64] = {};
  std::string rev = fgets(buf, sizeof buf, p) ? trim(buf) : "";
  pclose(p);
  return rev;
}

std::string now_utc() {
  std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

std::string joined_command(int argc, char** argv) {
  std::string s = std::filesystem::path(argv[0]).filename().string();
  for (int i = 1; i < argc; ++i) s += std::string(" ") + argv[i];
  return s;
}

nlohmann::json result_header(const std::string& benchmark, int issue, const std::string& command, bool quick,
                             const std::string& json_out) {
  nlohmann::json r;
  r["benchmark"] = benchmark;
  r["issue"] = issue;
  r["generated"] = now_utc();
  r["command"] = command;
  r["mode"] = quick ? "quick" : "full";
  r["json_out"] = json_out;
  r["machine"] = machine_facts();
  r["machine"]["loadavg_start"] = load_average();
  r["build"] = {{"type", FWVR_BENCH_BUILD_TYPE}, {"library_march_native", FWVR_LIB_NATIVE != 0},
                {"revision", source_revision(FWVR_SOURCE_DIR)}};
  return r;
}

void publish_result(const std::string& program, const nlohmann::json& result, const std::string& json_out,
                    const std::string& report, const std::string& section, const std::string& markdown) {
  write_text_file(json_out, result.dump(2) + "\n");
  if (report != "none") splice_report_section(report, section, markdown);
  std::cout << markdown;
  char wall[32];
  std::snprintf(wall, sizeof wall, "%.1f", result.value("wall_s", 0.0));
  std::cerr << program << ": wrote " << json_out << (report != "none" ? " and " + report : "") << " in " << wall << " s\n";
}

int guarded_main(const std::string& program, int (*impl)(int, char**), int argc, char** argv) {
  try {
    return impl(argc, argv);
  } catch (const fwvr::Error& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return e.exit_code();
  } catch (const std::exception& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return 1;
  }
}

std::size_t proc_status_bytes(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) return std::stoull(line.substr(std::strlen(key))) * 1024;
  return 0;
}

nlohmann::json device_facts(const DeviceInfo& d) {
  return {{"name", d.name}, {"platform", d.platform}, {"version", d.version}, {"driver", d.driver}, {"type", d.type},
          {"compute_units", d.compute_units}, {"global_memory_mib", double(d.global_memory) / (1024.0 * 1024.0)}};
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

void run_plot_script(const std::string& program, const std::string& python, const std::string& script,
                     const std::vector<std::string>& args, nlohmann::json& chart) {
  std::string quoted;
  for (const auto& a : args) quoted += " " + shell_quote(a);
  chart["written"] = false;
  if (std::system((shell_quote(python) + " -c 'import matplotlib' >/dev/null 2>&1").c_str()) != 0) {
    chart["message"] = "chart skipped: " + python + " has no matplotlib (pip install matplotlib, then run " + python + " bench/" +
                       script + quoted + ")";
  } else {
    int rc = std::system((shell_quote(python) + " " + shell_quote(std::string(FWVR_SOURCE_DIR) + "/bench/" + script) + quoted).c_str());
    chart["written"] = rc == 0;
    chart["message"] = rc == 0 ? "chart written by bench/" + script : "bench/" + script + " failed (rc " + std::to_string(rc) + ")";
  }
  if (!chart["written"].get<bool>()) std::cerr << program << ": " << chart["message"].get<std::string>() << "\n";
}

bool parse_cli(CLI::App& app, int argc, char** argv, int& rc) {
  try {
    app.parse(argc, argv);
    return true;
  } catch (const CLI::ParseError& e) {
    rc = app.exit(e) == 0 ? 0 : 2;
    return false;
  }
}

std::string default_result_path(const std::string& stem, bool quick, const std::string& ext) {
  return std::string(FWVR_SOURCE_DIR) + "/bench/results/" + stem + (quick ? "_quick." : ".") + ext;
}

std::string default_report_path(bool quick) { return quick ? "none" : std::string(FWVR_SOURCE_DIR) + "/bench/results/REPORT.md"; }

}  // namespace fwvr::bench
