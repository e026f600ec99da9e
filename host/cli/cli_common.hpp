#pragma once
// Options shared by the fwvr subcommands and the helpers that turn them into library calls.
#include <CLI/CLI.hpp>
#include <functional>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "fwvr/accuracy.hpp"
#include "fwvr/device.hpp"
#include "fwvr/fourier_wavelet.hpp"
#include "fwvr/io.hpp"
#include "fwvr/render.hpp"
#include "fwvr/values.hpp"
#include "fwvr/volume.hpp"

namespace fwvr::cli {

struct VolumeOptions {
  std::string spec;                 // file path or phantom:NAME[:N] (the first of `inputs`)
  std::vector<std::string> inputs;  // every VOLUME argument: several are the files of one DICOM series
  std::string dims, type, spacing, endian = "little";
  std::string origin, direction;  // .npy / .raw: the index-to-world transform (docs/geometry.md)
  std::string series;             // DICOM: SeriesInstanceUID
  // The view-stack commands: a direction matrix that only permutes and flips axes is taken
  // out by reordering the voxels (exact, no interpolation), so index axes = world axes.
  bool axis_align = false;
  std::string values = "auto";
  void add(CLI::App& app);
};

// "X,Y,Z" → three finite numbers (Error(Usage) naming `flag`).
Vec3 parse_vec3(const std::string& text, const std::string& flag);
// --view NAME / --theta / --phi / --isocenter of one view (degrees); `name` wins when set.
struct ViewFlags {
  std::optional<double> theta, phi;
  std::string name;       // --view AP|PA|LL|RL|SI|IS
  std::string isocenter;  // --isocenter X,Y,Z (world)
  void add(CLI::App& app);
  // Resolves --view into theta/phi (Error(Usage) when both are given or the name is unknown).
  void resolve();
  std::optional<Vec3> iso() const;
};

struct LoadedVolume {
  Volume volume;
  std::string value_map;  // the mapping applied
  double load_ms = 0;
  // A slab's automatic value mapping waits for the whole volume's minimum
  // (finish_value_mapping): whether it waits, and this slab's least value (+inf if empty).
  bool mapping_pending = false;
  double slab_min = 0;
};
// A spectrum split's slab-wise read (SpectrumPartition::slab_input): this rank's z-planes.
struct SlabRequest {
  int part = 0, parts = 1;
};
struct RenderSettings;
// What a load is for: the settings and device the memory plan is checked against.
struct PlanRequest {
  const RenderSettings* settings = nullptr;
  const DeviceInfo* device = nullptr;
  // Instead of `device`: the device still opening (render opens it while the volume loads).
  // load_volume waits for it before reading the voxels, unless the volume is at most
  // kDeferredPlanBytes as float32: then reading first costs little, and the plan is checked
  // once the voxels are read and the device is open.
  std::function<const DeviceInfo*()> await_device;
};
inline constexpr double kDeferredPlanBytes = 256.0 * (1 << 20);
// The header alone (no voxels) with spacing validated and --spacing applied: dims,
// spacing, source and stored type. Phantoms are generated (they are small by construction).
Volume probe_volume(const VolumeOptions& options);
// Checks a probed header against a render request before any voxel is read: the image
// geometry (--size, --pixel) and, with --crop off, the whole memory plan against the
// device and the host's available memory. Error naming the file or the option.
void check_plan(const Volume& header, const PlanRequest& request);
// probe_volume, check_plan (when `plan` is given), then the voxels, the value mapping and
// the float32-range check of the values.
// With `slab`, only the part's part_planes are read (the volume's header otherwise whole); an
// automatic value mapping is then left pending (mapping_pending), since it depends on the
// whole volume's minimum.
LoadedVolume load_volume(const VolumeOptions& options, const PlanRequest* plan = nullptr,
                         const SlabRequest* slab = nullptr);
// A pending automatic mapping applied, decided on `volume_min` (the least value over every
// slab), and the values checked: what load_volume does for a whole volume.
void finish_value_mapping(LoadedVolume& loaded, double volume_min);

// What precompute, orbit, progressive and serve start from: the options parsed first (a bad
// flag is reported before anything is opened), the device opened, the volume loaded once its
// memory plan fits that device, and the FWVR renderer built over it.
struct FwvrSession {
  FwvrSession(const VolumeOptions& volume, const RenderSettings& settings);
  SpectrumOptions spectrum;
  WaveletOptions wavelet;
  FftBackend fft;
  Device device;
  LoadedVolume loaded;
  AccuracyPlan accuracy;  // the plan for --tol (spectrum holds its options)
  FwvrRenderer renderer;
};

struct RenderSettings {
  std::string method = "fvr";
  std::string wavelet = "bspline4";
  int levels = 0;       // 0: from the data size
  int level = 0;        // --level K for --method fwvr
  bool native = false;  // level-K image at its own resolution
  bool pyramidal = false;
  double step = 0;     // --method raycast: world units per sample (0: half the smallest spacing)
  bool cubic = false;  // --method raycast: Catmull-Rom sampling
  // Unset unless given: the accuracy planner then chooses the kernel / the padding for --tol.
  std::string kernel;
  std::optional<double> pad;
  // --tol: target relative L2 error (1e-3 unless given). Only a given one is refused when it
  // cannot be met; with a given --kernel the default falls back to --pad 0.2.
  std::optional<double> tol;
  double views_hint = 1;              // expected views per preprocessing (the command sets it)
  std::string max_memory;             // --max-memory SIZE (empty: the library's default budget)
  std::string precision = "float32";  // --precision float32|int16
  std::string crop = "off";           // --crop auto|off
  int taper = 0;                      // --taper N: raised-cosine planes beyond cut faces
  bool no_deapodize = false;
  bool no_prefilter = false;
  std::string size;  // W or WxH
  std::optional<double> pixel;
  std::string fft = "auto";
  std::string device;
  void add(CLI::App& app);
  // --tol, --kernel, --pad, --size, --pixel, --fft, --device, --taper: shared by every command that renders.
  // --kernel, and --interp as its deprecated alias (one warning line when used).
  void add_kernel(CLI::App& app, const std::string& help);
  void add_common(CLI::App& app);
  void add_spectrum(CLI::App& app);  // --precision, --crop (also used by fwvr info)
  void add_taper(CLI::App& app);     // --taper (in add_common; fwvr info adds it alone)
  void add_memory(CLI::App& app);    // --max-memory (in add_common; fwvr info adds it alone)
  // The options as given: plan_kernel / plan_pad where --kernel / --pad are not.
  SpectrumOptions spectrum() const;
  WaveletOptions wavelet_options() const;
  void add_wavelet(CLI::App& app);  // --wavelet, --levels, --pyramidal
  // fwvr view and serve, one FWVR session answering many views: add_common, add_spectrum,
  // add_wavelet and --no-deapod, planned for kInteractiveViews as the stack family is.
  void add_session(CLI::App& app);
  ImageGeometry geometry(const ImageGeometry& fallback) const;
};

// The accuracy plan for the loaded volume (fwvr::plan_accuracy); a tolerance that cannot be
// met is refused here, before the spectrum is allocated. `options` becomes the plan's.
AccuracyPlan plan_accuracy_for(const Volume& volume, SpectrumOptions& options, const ImageGeometry& image,
                               const DeviceInfo& device, bool tolerance_given = true);
nlohmann::json to_json(const AccuracyPlan& plan);

nlohmann::json to_json(const DeviceInfo& info);
nlohmann::json to_json(const LoadedVolume& loaded);  // source, dims, spacing, type, value map, load ms
nlohmann::json to_json(const ImageGeometry& geometry);
nlohmann::json to_json(const FrameTimes& t);
nlohmann::json to_json(const PreprocessTimes& t);
nlohmann::json to_json(const SpectrumGeometry& g);
nlohmann::json to_json(const WaveletTimes& t);

// --plan-cache MIB (fwvr serve, fwvr view): the bytes the renderer's per-image-geometry caches
// may hold (FwvrRenderer::set_cache_budget); Error(Usage) unless 0..1048576.
void add_plan_cache_option(CLI::App& cmd, double& mib);
void check_plan_cache(double mib);

}  // namespace fwvr::cli
