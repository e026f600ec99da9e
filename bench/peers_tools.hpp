#pragma once
// File and process plumbing of fwvr-peers: what the external peers (plastimatch, the
// FINUFFT script) read and write, and how their wall time is taken.
#include <array>
#include <complex>
#include <string>
#include <vector>

#include "fwvr/image.hpp"
#include "fwvr/volume.hpp"

namespace fwvr::bench {

// MetaImage (.mha, attached float32 data) with the Offset that puts the volume's centre
// at the world origin (DESIGN.md), so ITK-based tools see our world coordinates.
void write_mha_float(const std::string& path, const Volume& volume);

// A grey PFM as plastimatch writes it. plastimatch stores the top row first (checked:
// the image matched FVR only unflipped), not bottom-first as the PFM spec says, so the
// rows are returned in file order; `bottom_first` flips them for spec-conforming writers.
Image read_pfm(const std::string& path, bool bottom_first = false);

// NumPy .npy writers (little-endian, C order) for the FINUFFT script.
void write_npy_f4(const std::string& path, const std::vector<float>& data, const std::vector<std::size_t>& shape);
void write_npy_f8(const std::string& path, const std::vector<double>& data, const std::vector<std::size_t>& shape);
void write_npy_c8(const std::string& path, const std::vector<std::complex<float>>& data);

// Runs `command` through /bin/sh with stdout+stderr appended to `log`; returns the exit
// status and the wall time in ms (process start-up included).
struct ProcessRun {
  int status = -1;
  double wall_ms = 0;
};
ProcessRun run_process(const std::string& command, const std::string& log);

// True when `program` is an executable found on PATH (or an existing path).
bool have_program(const std::string& program);

}  // namespace fwvr::bench
