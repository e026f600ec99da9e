#pragma once
// Small, self-contained helpers of fwvr-bench: robust statistics, machine facts,
// the view spiral, the 2× volume reduction, the roofline limits of this machine and
// splicing one generated section into bench/results/REPORT.md.
#include <array>
#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "fwvr/device.hpp"
#include "fwvr/view.hpp"
#include "fwvr/volume.hpp"

namespace CLI { class App; }

namespace fwvr::bench {

using Clock = std::chrono::steady_clock;
inline double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Order statistics of a sample. Shared machines jitter 1.5–2× (measured-facts.md), so
// the report leads with the median and keeps min/p90 to show the spread.
struct Stats {
  double median = 0, min = 0, p90 = 0, max = 0;
  std::size_t count = 0;
};
Stats stats_of(std::vector<double> sample);
nlohmann::json to_json(const Stats& s);

// What the numbers were measured on: CPU model, logical cores, RAM, kernel, threads.
nlohmann::json machine_facts();
// The 1/5/15-minute load averages: on a machine shared with others' builds and tests
// they tell how much of a result is contention rather than code.
std::array<double, 3> load_average();

// n views spread evenly over the whole sphere (Fibonacci spiral): θ from the pole to
// the opposite pole, φ advancing by the golden angle, so axis-aligned and oblique
// slices (different gather patterns) are both sampled.
std::vector<View> spiral_views(int n);

// Averages 2×2×2 blocks: 256×256×113 → 128×128×56 (a trailing odd slice is dropped),
// spacing doubled. The "128³-class" volume of the benchmark.
Volume downsample2(const Volume& v);

// Limits of the machine the project runs on, from shared/notes/measured-facts.md. They
// are references for the roofline columns, not measurements of this run.
struct MachineLimits {
  double triad_gbs = 35.0;        // STREAM-style triad, 2 threads (33–40 GB/s)
  double fp32_gflops = 229.0;     // tight FMA loop, both cores
  // FFTW single precision, 2 threads, MEASURE plans (measured-facts.md FFT table).
  double fftw_c2c_640sq_ms = 0.67;
  double fftw_r2c_320cube_ms = 75.0;
};
// FFTW's benchFFT convention: 5 N log2 N flops for a complex transform of N points.
double fft_flops(double n_points);
nlohmann::json limits_json(const MachineLimits& l);

// Replaces the text between `<!-- NAME:begin -->` and `<!-- NAME:end -->` in the
// markdown file (creating the file, or appending the section, as needed) so that other
// generators' sections in the same report survive a rerun. Written via rename.
void splice_report_section(const std::string& path, const std::string& name, const std::string& body);

// Writes text to path through a temporary file and rename (no partial results).
void write_text_file(const std::string& path, const std::string& text);

// The current time, UTC, ISO 8601.
std::string now_utc();

// The program name and arguments as one line, for the result's "command" field.
std::string joined_command(int argc, char** argv);

// The fields every result starts with: what ran, when and how, the machine (with the load
// average at the start) and the build (type, -march=native, source revision).
nlohmann::json result_header(const std::string& benchmark, int issue, const std::string& command, bool quick,
                             const std::string& json_out);

// The end of every benchmark run: writes the JSON result, splices `markdown` into the
// report's `section` (unless report is "none"), prints the markdown and a summary line.
void publish_result(const std::string& program, const nlohmann::json& result, const std::string& json_out,
                    const std::string& report, const std::string& section, const std::string& markdown);

// Runs a benchmark's real main; fwvr::Error and other exceptions become one stderr line
// and the DESIGN.md exit codes.
int guarded_main(const std::string& program, int (*impl)(int, char**), int argc, char** argv);

// VmRSS:, VmHWM:, ... of this process from /proc/self/status, in bytes (0 if unavailable).
std::size_t proc_status_bytes(const char* key);

// The device's name, platform, version, driver, type, compute units and memory, for a result.
nlohmann::json device_facts(const DeviceInfo& device);

// Quotes a string for /bin/sh.
std::string shell_quote(const std::string& s);

// Draws a chart: `python bench/SCRIPT ARGS...` (each argument shell-quoted). Sets
// chart["written"] and chart["message"]; without matplotlib the chart is skipped with a
// message saying how to draw it later. Unless written, the message goes to stderr as
// "PROGRAM: message".
void run_plot_script(const std::string& program, const std::string& python, const std::string& script,
                     const std::vector<std::string>& args, nlohmann::json& chart);

// CLI11 parsing with the DESIGN.md exit codes: true to go on; false with `rc` set to 0
// (--help printed) or 2 (the usage error printed).
bool parse_cli(CLI::App& app, int argc, char** argv, int& rc);

// Where a run's outputs go unless the command line says otherwise: bench/results/STEM.EXT
// (STEM_quick.EXT for a --quick smoke run, which is not tracked), and REPORT.md ("none"
// for --quick, so a smoke run never touches the published report).
std::string default_result_path(const std::string& stem, bool quick, const std::string& ext = "json");
std::string default_report_path(bool quick);

// `git rev-parse --short HEAD` of the source tree (read-only), or "" if unavailable.
std::string source_revision(const std::string& source_dir);

}  // namespace fwvr::bench
