// The preprocessing pipeline strung together: plan → stage 1 (plane_stage.cpp) → map the
// device buffer → stage 2 (column_fft.cpp) → unmap and upload the scales.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <limits>

#include "cl/cl_error.hpp"
#include "fwvr/error.hpp"
#include "fwvr/validation.hpp"
#include "pipeline/spectrum.hpp"
#include "pipeline/spectrum_reads.hpp"
#include "pipeline/taper.hpp"

namespace fwvr::detail {

namespace {
// Known views' bins are computed alone while they are under this fraction of the stored bins
// (beyond it the whole spectrum costs little more), and their plane values kept compact while
// under this fraction of the whole planes.
constexpr double kMaxReadFraction = 0.5;

// Stage 2 into the device buffer: mapped for writing, filled by column_ffts, unmapped and waited
// for (also when column_ffts throws, so the buffer is never left mapped). `poison` fills it
// with NaN first (tests: a bin left unbuilt must not read as a plausible 0). Returns
// column_ffts' milliseconds; the unmap's go to unmap_ms.
double fill_spectrum_buffer(DeviceState& device, cl_mem buffer, std::size_t bytes, PlaneSpectra& planes,
                            const SpectrumGeometry& g, const BinFootprint& footprint, bool poison,
                            std::vector<float>& scales, double& plan_ms, double& unmap_ms) {
  cl_command_queue q = device.queue.get();
  cl_int err = CL_SUCCESS;
  void* mapped =
      clEnqueueMapBuffer(q, buffer, CL_TRUE, CL_MAP_WRITE_INVALIDATE_REGION, 0, bytes, 0, nullptr, nullptr, &err);
  cl::check(err, "clEnqueueMapBuffer(spectrum)");
  if (poison) {
    auto* f = static_cast<float*>(mapped);
    std::fill(f, f + bytes / sizeof(float), std::numeric_limits<float>::quiet_NaN());
  }
  double column_ms = 0;
  try {
    column_ms = column_ffts(planes, g, footprint, mapped, scales, plan_ms);
  } catch (...) {
    clEnqueueUnmapMemObject(q, buffer, mapped, 0, nullptr, nullptr);
    clFinish(q);
    throw;
  }
  const auto t0 = std::chrono::steady_clock::now();
  cl::check(clEnqueueUnmapMemObject(q, buffer, mapped, 0, nullptr, nullptr), "clEnqueueUnmapMemObject(spectrum)");
  cl::check(clFinish(q), "clFinish(spectrum)");
  unmap_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return column_ms;
}
}  // namespace

std::string DeviceSpectrum::build_options() const {
  std::string o = kernel.build_options();
  if (geometry.precision == Precision::int16)
    o += " -DPRECISION_INT16=1 -DQBX=" + std::to_string(geometry.quant_block[0]) +
         " -DQBY=" + std::to_string(geometry.quant_block[1]) + " -DQBZ=" + std::to_string(geometry.quant_block[2]);
  return o;
}

DeviceSpectrum build_device_spectrum(DeviceState& device, const Volume& volume, const SpectrumOptions& options,
                                     const std::function<void(const DeviceSpectrum&)>& planned) {
  const auto t_start = std::chrono::steady_clock::now();
  auto ms_since = [](std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  DeviceSpectrum out;
  const KernelOptions kernel_opts = kernel_options(options);
  const StorageOptions storage = storage_options(options);
  const ScopeOptions scope = scope_options(options);
  const SpectrumPartition* partition = scope.partition;
  refuse_slab_taper(storage, scope);
  // The planes the voxels hold (their count checked below, after the memory plan has named
  // any absurd size).
  const PlaneRange held_z = partition_planes(volume.dims[2], partition);
  // With a taper the spectrum is the tapered copy's (its box holds the taper planes), placed
  // in the original volume's frame; the copy lives for the preprocessing only.
  detail::TaperedVolume tapered;
  if (storage.taper_planes != 0) tapered = taper_cut_faces(volume, storage.taper_planes);
  const Volume& source = tapered.any() ? tapered.volume : volume;
  SpectrumOptions untapered = options;
  untapered.taper_planes = 0;
  out.geometry = plan_spectrum(source, untapered);
  if (tapered.any()) to_original_frame(out.geometry, volume, tapered);
  const auto& g = out.geometry;
  double oversampling = 1e9;
  for (int a = 0; a < 3; ++a) oversampling = std::min(oversampling, double(g.padded[a]) / double(g.box[a]));
  out.kernel = make_kernel_function(kernel_opts.kernel, oversampling, kernel_opts.es_beta);
  // The bins held: a partition's part, else all (the known views' below, once the memory plan
  // and the values are checked).
  out.footprint =
      partition_footprint(g, out.kernel.width, partition ? partition->part : 0, partition ? partition->parts : 1);
  // A part that fails here (its node's memory, say) still joins the exchange, so that every
  // part fails at once instead of waiting for it (exchange_planes).
  std::exception_ptr failed;
  try {
    out.plan = plan_memory(g, volume.dims[0] * volume.dims[1] * held_z.count() + tapered.volume.count(),
                           default_image_geometry(g.dims, g.spacing), device.info, partition, out.kernel.width,
                           options.max_memory);
    if (!out.plan.problem.empty()) {
      // Re-plan through the public entry point to name an option that fits.
      out.plan = fwvr::plan_memory(volume, options, default_image_geometry(g.dims, g.spacing), device.info);
      require_fits(out.plan);
    }
    checked_partition_planes(volume, storage, scope);
    validation::check_volume_values(volume);
  } catch (...) {
    if (!out.partitioned()) throw;
    failed = std::current_exception();
  }
  if (planned && !failed) planned(out);

  // Known views: the bins their slices read, when that is under half of them (float32 and
  // whole only: int16 block scales and a partition's slabs take whole blocks and rows), and
  // the plane values those come from, when compact planes pay.
  PlaneShare share{partition_planes(source.dims[2], partition), 0, long(g.box[2]), {}};
  if (scope.known()) {
    const SliceGrid grid{slice_grid_size(g, scope.known_geometry, 4), scope.known_geometry};
    std::vector<SliceTables> tables;
    for (const View& v : *scope.known_views) {
      tables.push_back(make_slice_tables(g, v, grid));
      out.served.push_back(slice_bins_key(tables.back()));
    }
    if (g.precision == Precision::float32 && !out.partitioned()) {
      BinFootprint known = known_views_footprint(g, out.kernel.width, tables, grid.size);
      if (known.fraction() < kMaxReadFraction) {
        out.built_fraction = known.fraction();
        out.footprint = std::move(known);
        share.keep = plane_values(g, out.footprint);
        // Compact planes pay while they hold well under the whole planes.
        const double whole_plane = double(g.padded[0] / 2 + 1) * double(g.padded[1]);
        if (double(share.keep.size()) > kMaxReadFraction * whole_plane) share.keep.clear();
      }
    }
  }

  PlaneSpectra planes = out.partitioned()
                            ? exchange_planes(source, share.held, g, out.kernel, kernel_opts, *partition, failed)
                            : weight_pad_planes(source, g, out.kernel, kernel_opts, share);
  out.times.plane_stage_ms = planes.ms;
  out.fft_plan_ms = planes.plan_ms;

  const SpectrumGeometry held = footprint_geometry(g, out.footprint);  // the buffer's layout
  const std::size_t stored_bytes = std::max<std::size_t>(held.bins(), 1) * held.bytes_per_bin();
  const bool some_bins = out.footprint.limits_columns();
  out.buffer = create_buffer(device, CL_MEM_READ_ONLY | CL_MEM_ALLOC_HOST_PTR, stored_bytes, "spectrum");
  // Tests: the bins left unbuilt read as NaN, so an image that used one cannot pass as finite
  // (a fresh allocation would read as zeros, which could hide a bin missed).
  const bool poison = some_bins && std::getenv("FWVR_TEST_POISON_UNBUILT_BINS");
  std::vector<float> scales;
  double unmap_ms = 0;
  out.times.column_fft_ms = fill_spectrum_buffer(device, out.buffer.get(), stored_bytes, planes, g, out.footprint,
                                                 poison, scales, out.fft_plan_ms, unmap_ms);
  auto t0 = std::chrono::steady_clock::now();
  out.scales = create_buffer(device, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, scales.size() * sizeof(float),
                             "spectrum scales", scales.data());
  out.times.upload_ms = unmap_ms + ms_since(t0);
  out.times.total_ms = ms_since(t_start);
  return out;
}

void rebuild_device_spectrum(DeviceState& device, DeviceSpectrum& spectrum, const Volume& volume,
                             const SpectrumOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  const SpectrumGeometry& g = spectrum.geometry;
  if (g.precision != Precision::float32 || spectrum.partitioned() || spectrum.footprint.limits_columns() ||
      options.taper_planes != 0 || options.crop)
    fail(ErrorKind::Other, "internal: only a whole float32 spectrum without taper or crop is rebuilt in place");
  if (volume.dims != g.dims || volume.size() != volume.count())
    fail(ErrorKind::Usage, "the new volume's size does not match the plan's grid");
  validation::check_volume_values(volume);
  const PlaneShare share{partition_planes(volume.dims[2], nullptr), 0, long(g.box[2]), {}};
  PlaneSpectra planes = weight_pad_planes(volume, g, spectrum.kernel, kernel_options(options), share);
  spectrum.times.plane_stage_ms = planes.ms;
  const std::size_t stored_bytes = std::max<std::size_t>(g.bins(), 1) * g.bytes_per_bin();
  std::vector<float> scales;
  double plan_ms = 0;
  spectrum.times.column_fft_ms =
      fill_spectrum_buffer(device, spectrum.buffer.get(), stored_bytes, planes, g, spectrum.footprint, false, scales,
                           plan_ms, spectrum.times.upload_ms);
  auto ms_since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
  };
  spectrum.times.total_ms = ms_since(t_start);
}

}  // namespace fwvr::detail
