// Algorithm 3: the (θi, φj) stack of level-M approximation coefficients, its .fwvs file,
// the interpolation kernel (kernels/view_interp.cl) and the interaction replay.
//
// Stack file (.fwvs, little-endian), version 2 (version 1 had no 'hemisphere' field):
//   "FWVSTACK" | u32 version | u32 header bytes | fields (see header_bytes) | u32 CRC32
//   | payload: nodes × n × n complex float32, ring by ring (StackInfo::ring_offset).
// The CRC32 (zlib) covers the header (CRC field zeroed) and the payload.
#include "fwvr/interp.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>

#include "device/cl_error.hpp"
#include "fwvr/error.hpp"
#include "io/atomic_file.hpp"
#include "io/io_util.hpp"
#include "render/fwvr_impl.hpp"
#include "validation/numeric_limits.hpp"
#include "validation/stack_header_check.hpp"

static_assert(std::endian::native == std::endian::little, "the .fwvs reader/writer assumes a little-endian host");

namespace fwvr {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr char kMagic[8] = {'F', 'W', 'V', 'S', 'T', 'A', 'C', 'K'};
constexpr std::uint32_t kVersion = 2;
constexpr std::uint32_t kComplexFloat32 = 1;
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

template <typename T>
void set_arg(cl_kernel k, cl_uint index, const T& value) {
  cl::check(clSetKernelArg(k, index, sizeof(T), &value), "clSetKernelArg");
}

int grid_count(double range_deg, double step_deg, const char* option) {
  if (!(step_deg > 0) || !std::isfinite(step_deg) || step_deg > range_deg)
    fail(ErrorKind::Usage, std::string(option) + " " + std::to_string(step_deg) + ": must be in (0, " + std::to_string(int(range_deg)) + "]");
  double n = range_deg / step_deg;
  // Bounded before the int conversion (and as the stack reader bounds Nθ, Nφ).
  if (!(n <= 100000)) fail(ErrorKind::Usage, std::string(option) + " " + validation::number(step_deg) + ": more than 100000 steps in " + std::to_string(int(range_deg)) + " degrees");
  if (std::fabs(n - std::round(n)) > 1e-6)
    fail(ErrorKind::Usage, std::string(option) + " " + std::to_string(step_deg) + ": must divide " + std::to_string(int(range_deg)) + " degrees");
  return int(std::round(n));
}

// Fixed-size fields of the header, in file order.
struct Header {
  std::array<std::uint64_t, 3> dims{};
  std::array<double, 3> spacing{};
  std::uint64_t fingerprint = 0;
  std::array<std::uint64_t, 3> padded{};
  double pad = 0;
  std::string interp;  // 16 bytes
  std::uint8_t deapodize = 0, prefilter = 0;
  std::string wavelet;  // 32 bytes
  std::int32_t levels = 0;
  std::int32_t ntheta = 0, nphi = 0, pole_refine = 1, hemisphere = 0;
  std::int32_t slice_size = 0, coef_size = 0;
  std::int32_t width = 0, height = 0;
  double pixel = 0;
  std::uint32_t element_type = kComplexFloat32;
  std::uint64_t payload_bytes = 0;
};

struct Writer {
  std::string s;
  template <typename T>
  void put(const T& v) {
    s.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void put_text(const std::string& t, std::size_t n) {
    std::string f = t.substr(0, n);
    f.resize(n, '\0');
    s += f;
  }
};

struct Reader {
  const std::string& s;
  std::size_t pos = 0;
  const std::string& path;
  template <typename T>
  T get(const char* field) {
    if (pos + sizeof(T) > s.size()) fail(ErrorKind::Data, path + ": truncated stack file (header field '" + field + "')");
    T v;
    std::memcpy(&v, s.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::string get_text(std::size_t n, const char* field) {
    if (pos + n > s.size()) fail(ErrorKind::Data, path + ": truncated stack file (header field '" + field + "')");
    std::string t(s.data() + pos, n);
    pos += n;
    t.resize(std::strlen(t.c_str()));
    return t;
  }
};

std::string header_bytes(const Header& h) {
  Writer w;
  w.s.append(kMagic, 8);
  w.put(kVersion);
  w.put(std::uint32_t(0));  // header size, patched below
  for (auto d : h.dims) w.put(d);
  for (auto d : h.spacing) w.put(d);
  w.put(h.fingerprint);
  for (auto d : h.padded) w.put(d);
  w.put(h.pad);
  w.put_text(h.interp, 16);
  w.put(h.deapodize);
  w.put(h.prefilter);
  w.put_text(h.wavelet, 32);
  w.put(h.levels);
  w.put(h.ntheta);
  w.put(h.nphi);
  w.put(h.pole_refine);
  w.put(h.hemisphere);
  w.put(h.slice_size);
  w.put(h.coef_size);
  w.put(h.width);
  w.put(h.height);
  w.put(h.pixel);
  w.put(h.element_type);
  w.put(h.payload_bytes);
  w.put(std::uint32_t(0));  // CRC32, patched by the caller
  auto size = std::uint32_t(w.s.size());
  std::memcpy(w.s.data() + 12, &size, 4);
  return w.s;
}

std::uint32_t crc_of(const std::string& header, const char* payload, std::size_t bytes) {
  return io::crc32_update(io::crc32_update(0, header.data(), header.size()), payload, bytes);
}

Header header_for(FwvrRenderer& r, std::uint64_t fingerprint) {
  Header h;
  const auto& g = r.fvr().spectrum();
  const auto& o = r.fvr().options();
  for (int a = 0; a < 3; ++a) {
    h.dims[a] = g.dims[a];
    h.padded[a] = g.padded[a];
    h.spacing[a] = g.spacing[a];
  }
  h.fingerprint = fingerprint;
  h.pad = o.pad;
  h.interp = interp_name(o.interp);
  h.deapodize = o.deapodize;
  h.prefilter = o.prefilter;
  h.wavelet = r.wavelet();
  h.levels = r.levels();
  return h;
}

}  // namespace

ViewScheme parse_view_scheme(const std::string& name) {
  if (name == "bilinear") return ViewScheme::bilinear;
  if (name == "cubic") return ViewScheme::cubic;
  if (name == "aligned") return ViewScheme::aligned;
  fail(ErrorKind::Usage, "--view-interp '" + name + "': expected bilinear, cubic or aligned");
}
std::string view_scheme_name(ViewScheme s) { return s == ViewScheme::cubic ? "cubic" : s == ViewScheme::aligned ? "aligned" : "bilinear"; }

double StackInfo::dtheta() const { return (hemisphere ? kPi / 2 : kPi) / (ntheta - 1); }
double StackInfo::dphi() const { return 2.0 * kPi / nphi; }
void StackInfo::layout() {
  ring_nphi.assign(std::size_t(ntheta), nphi);
  ring_offset.assign(std::size_t(ntheta), 0);
  nodes = 0;
  for (int i = 0; i < ntheta; ++i) {
    // Latitude-adaptive azimuths: ⌈K cos θi⌉ times as many, so the in-plane rotation
    // between azimuth neighbours, cos θi · Δφ / k, stays ≤ Δφ / K (the pole's problem).
    int k = std::max(1, int(std::ceil(pole_refine * std::fabs(std::cos(i * dtheta())) - 1e-9)));
    ring_nphi[std::size_t(i)] = nphi * k;
    ring_offset[std::size_t(i)] = nodes;
    nodes += nphi * k;
  }
}

std::uint64_t volume_fingerprint(const Volume& v) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const void* p, std::size_t n) {
    auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  };
  mix(v.dims.data(), sizeof v.dims);
  mix(v.spacing.data(), sizeof v.spacing);
  // Word-wise FNV-1a over the voxels (bytes would cost ~30 ms for a 256³ volume).
  for (float f : v.voxels) {
    std::uint32_t w;
    std::memcpy(&w, &f, 4);
    h ^= w;
    h *= 1099511628211ull;
  }
  return h;
}

namespace detail {

struct ViewStackImpl {
  FwvrRenderer* renderer = nullptr;
  FwvrImpl* fwvr = nullptr;
  StackInfo info;
  std::uint64_t fingerprint = 0;
  cl::Mem stack, out;
  cl::Kernel kernel, mirror_kernel;
  std::optional<std::size_t> interp_rows;  // rows per work-group of view_interp (0: the device's choice), found once

  DeviceState& state() { return fwvr->fvr_.internals().state_; }
  std::size_t plane_bytes() const { return std::size_t(info.coef_size) * info.coef_size * sizeof(cl_float2); }

  void allocate() {
    auto& st = state();
    info.bytes = plane_bytes() * std::size_t(info.nodes);
    stack = create_buffer(st, CL_MEM_READ_WRITE, info.bytes, "view-interpolation stack");
    cl_mem_flags flags = fwvr->fvr_.internals().resources(info.coef_size).fft->slice_flags();
    out = create_buffer(st, flags, plane_bytes(), "interpolated coefficients");
    kernel = st.kernel("view_interp.cl", "", "view_interp");
  }

  struct Ref {
    int node;
    int flags;
  };
  // Node of ring i (0..Nθ−1) and azimuth index j (any, wrapped).
  Ref ref(int i, int j) const {
    const int np = info.ring_nphi[std::size_t(i)];
    j = ((j % np) + np) % np;
    return {info.ring_offset[std::size_t(i)] + j, 0};
  }
  // Azimuth cell of φ on ring i: index j and fraction b.
  void cell(int i, double phi, int& j, double& b) const {
    const int np = info.ring_nphi[std::size_t(i)];
    double s = phi / (2 * kPi / np);
    double fj = std::floor(s);
    b = s - fj;
    if (b >= 1.0) {
      b = 0.0;
      fj += 1.0;
    }
    j = int(std::fmod(fj, double(np)));
  }

  struct Weights {
    int count = 0;
    std::array<int, 16> node{}, flags{};
    std::array<float, 16> weight{};
    void add(Ref r, double w) {
      if (w == 0.0) return;
      for (int q = 0; q < count; ++q)
        if (node[q] == r.node && flags[q] == r.flags) {
          weight[q] += float(w);
          return;
        }
      node[count] = r.node;
      flags[count] = r.flags;
      weight[count] = float(w);
      ++count;
    }
  };

  static std::array<double, 4> catmull_rom(double t) {
    const double t2 = t * t, t3 = t2 * t;
    return {0.5 * (-t3 + 2 * t2 - t), 0.5 * (3 * t3 - 5 * t2 + 2), 0.5 * (-3 * t3 + 4 * t2 + t), 0.5 * (t3 - t2)};
  }

  // The view in the stored θ range (φ in [0, 2π)), and whether the image is mirrored:
  // hemisphere stacks hold θ ≤ π/2 only and reach beyond through DESIGN.md's identity.
  View stored(const View& view, bool& mirror) const {
    double theta = view.theta, phi = view.phi;
    if (!std::isfinite(theta) || !std::isfinite(phi) || theta < -1e-12 || theta > kPi + 1e-12)
      fail(ErrorKind::Usage, "view: θ = " + std::to_string(theta) + " rad outside [0, π]");
    theta = std::clamp(theta, 0.0, kPi);
    mirror = info.hemisphere && theta > kPi / 2;
    if (mirror) {  // image(θ, φ) = mirror of image(π−θ, φ+π)
      theta = kPi - theta;
      phi += kPi;
    }
    phi = std::fmod(phi, 2 * kPi);
    if (phi < 0) phi += 2 * kPi;
    return {theta, phi};
  }

  // Weights for a view; for hemisphere stacks beyond π/2 `mirror_coefficients` flips every
  // node's columns in the coefficient domain (used for native images).
  Weights weights(const View& view, ViewScheme scheme, bool mirror_coefficients = false) const {
    bool beyond = false;
    View h = stored(view, beyond);
    Weights w = stored_weights(h, scheme);
    if (beyond && mirror_coefficients)
      for (int q = 0; q < w.count; ++q) w.flags[q] ^= 1;
    return w;
  }

  Weights stored_weights(const View& view, ViewScheme scheme) const {
    const double theta = view.theta, phi = view.phi;
    const double t = theta / info.dtheta();
    int i = std::min(int(std::floor(t)), info.ntheta - 2);
    double a = std::clamp(t - i, 0.0, 1.0);
    Weights w;
    if (scheme != ViewScheme::cubic) {
      // The paper's formula (each ring with its own azimuth step).
      int j0, j1;
      double b0, b1;
      cell(i, phi, j0, b0);
      cell(i + 1, phi, j1, b1);
      w.add(ref(i, j0), (1 - a) * (1 - b0));
      w.add(ref(i, j0 + 1), (1 - a) * b0);
      w.add(ref(i + 1, j1), a * (1 - b1));
      w.add(ref(i + 1, j1 + 1), a * b1);
    } else {
      // Catmull-Rom. Beyond a pole of the whole-sphere stack the rings continue through
      // it: view (−θ, φ) is view (θ, φ+π) with u and v reversed, i.e. that node rotated by
      // 180° in plane (view_interp.cl flags 3: exact at level 0, at level M up to the grid
      // asymmetry). Hemisphere stacks extrapolate linearly beyond θ = 0 and π/2
      // (C₋₁ = 2C₀ − C₁), as before.
      auto wa = catmull_rom(a);
      const int last = info.ntheta - 1;
      // One ring's Catmull-Rom in φ, weighted by `wt`.
      auto ring_add = [&](int ring, double wt, int flags = 0, double phi_shift = 0.0) {
        int j;
        double b;
        double ph = std::fmod(phi + phi_shift, 2 * kPi);
        cell(ring, ph, j, b);
        auto wb = catmull_rom(b);
        for (int q = 0; q < 4; ++q) {
          Ref r = ref(ring, j - 1 + q);
          r.flags = flags;
          w.add(r, wt * wb[q]);
        }
      };
      for (int p = 0; p < 4; ++p) {
        const int ring = i - 1 + p;
        if (!info.hemisphere && (ring < 0 || ring > last)) {
          ring_add(ring < 0 ? -ring : 2 * last - ring, wa[p], 3, kPi);
        } else if (ring < 0) {
          ring_add(0, 2 * wa[p]);
          ring_add(1, -wa[p]);
        } else if (ring > last) {
          ring_add(last, 2 * wa[p]);
          ring_add(last - 1, -wa[p]);
        } else {
          ring_add(ring, wa[p]);
        }
      }
    }
    return w;
  }

  double interpolate(const View& view, ViewScheme scheme, bool mirror_coefficients) { return run(weights(view, scheme, mirror_coefficients)); }

  // Whole rows per work-group, as few groups as the device allows but at least two (both
  // CPU cores): left to itself PoCL cuts the tiny n × n range into many groups, and their
  // dispatch dominated the frame (n = 54: kernel 0.26 → 0.14 ms, frame 0.38 → 0.23 ms).
  std::size_t rows_per_group(cl_kernel k, std::size_t n) {
    std::size_t max_group = 0;
    cl::check(clGetKernelWorkGroupInfo(k, state().device, CL_KERNEL_WORK_GROUP_SIZE, sizeof max_group, &max_group, nullptr),
              "clGetKernelWorkGroupInfo(view_interp)");
    std::size_t rows = 0;
    for (std::size_t d = 1; d <= n / 2; ++d)
      if (n % d == 0 && n * d <= max_group) rows = d;
    return rows;
  }

  double run(const Weights& w) {
    cl_int16 node{}, flags{};
    cl_float16 weight{};
    for (int q = 0; q < 16; ++q) {
      node.s[q] = q < w.count ? w.node[q] : 0;
      flags.s[q] = q < w.count ? w.flags[q] : 0;
      weight.s[q] = q < w.count ? w.weight[q] : 0.0f;
    }
    const cl_int n = info.coef_size, count = w.count;
    const float col_shift = float((info.geometry.width - 1) / double(info.slice_size));
    const float row_shift = float((info.geometry.height - 1) / double(info.slice_size));
    cl_kernel k = kernel.get();
    cl_mem st = stack.get(), o = out.get();
    set_arg(k, 0, st);
    set_arg(k, 1, n);
    set_arg(k, 2, count);
    set_arg(k, 3, node);
    set_arg(k, 4, weight);
    set_arg(k, 5, flags);
    set_arg(k, 6, col_shift);
    set_arg(k, 7, row_shift);
    set_arg(k, 8, o);
    std::size_t global[2] = {std::size_t(n), std::size_t(n)};
    if (!interp_rows) interp_rows = rows_per_group(k, std::size_t(n));
    const std::size_t rows = *interp_rows;
    std::size_t local[2] = {std::size_t(n), rows};
    cl::Event done;
    cl::check(clEnqueueNDRangeKernel(state().queue.get(), k, 2, nullptr, global, rows ? local : nullptr, 0, nullptr, done.out()),
              "clEnqueueNDRangeKernel(view_interp)");
    cl_event e = done.get();
    cl::check(clWaitForEvents(1, &e), "clWaitForEvents(view_interp)");
    return event_ms(e);
  }

  // dst = src (an n × n level-0 plane, n = the slice size) with its columns mirrored:
  // kernels/view_interp.cl. The phase table exp(−2πi·m·(W−1)/M0) per signed column
  // frequency m is made on first use.
  cl::Mem mirror_phase;
  void mirror_columns(cl_mem src, int n, cl_mem dst) {
    if (!mirror_kernel) {
      mirror_kernel = state().kernel("view_interp.cl", "", "mirror_columns");
      const double shift = (info.geometry.width - 1) / double(info.slice_size);
      std::vector<cl_float2> phase(static_cast<std::size_t>(n));
      for (int l = 0; l < n; ++l) {
        const int m = l < n / 2 ? l : l - n;
        // The Nyquist column is its own mirror: the real part keeps the image real.
        const double angle = -2 * kPi * m * shift;
        phase[std::size_t(l)] = m == -n / 2 ? cl_float2{{float(std::cos(angle)), 0.0f}} : cl_float2{{float(std::cos(angle)), float(std::sin(angle))}};
      }
      mirror_phase = create_buffer(state(), CL_MEM_READ_ONLY, phase.size() * sizeof(cl_float2), "mirror phase");
      cl::check(clEnqueueWriteBuffer(state().queue.get(), mirror_phase.get(), CL_TRUE, 0, phase.size() * sizeof(cl_float2), phase.data(), 0,
                                     nullptr, nullptr),
                "clEnqueueWriteBuffer(mirror phase)");
    }
    cl_kernel k = mirror_kernel.get();
    const cl_int nn = n;
    cl_mem ph = mirror_phase.get();
    set_arg(k, 0, src);
    set_arg(k, 1, nn);
    set_arg(k, 2, ph);
    set_arg(k, 3, dst);
    std::size_t global[2] = {std::size_t(n), std::size_t(n)};
    cl::check(clEnqueueNDRangeKernel(state().queue.get(), k, 2, nullptr, global, nullptr, 0, nullptr, nullptr),
              "clEnqueueNDRangeKernel(mirror_columns)");
  }

  // In-plane angle ψ of node view n against target view t: the node's frame carried onto
  // the target's direction by the smallest rotation, then measured against (u_t, v_t).
  static double inplane_angle(const View& n, const View& t) {
    Vec3 dn = n.direction(), dt = t.direction(), un = n.u(), ut = t.u(), vt = t.v();
    auto dot = [](const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
    auto cross = [](const Vec3& a, const Vec3& b) { return Vec3{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; };
    Vec3 k = cross(dn, dt);
    double c = dot(dn, dt), s2 = dot(k, k);
    Vec3 u = un;
    if (s2 > 1e-24) {
      Vec3 kxu = cross(k, un);
      double f = dot(k, un) * (1 - c) / s2;
      for (int a = 0; a < 3; ++a) u[a] = un[a] * c + kxu[a] + k[a] * f;
    }
    return std::atan2(dot(u, vt), dot(u, ut));
  }

  // acc += w · image rotated by ψ about (cx, cy): out(p) = in(R(−ψ) p), bilinear, 0 outside.
  static void add_rotated(const Image& in, double psi, double cx, double cy, double w, Image& acc) {
    const double c = std::cos(psi), s = std::sin(psi);
    for (int r = 0; r < in.height; ++r)
      for (int col = 0; col < in.width; ++col) {
        const double x = col - cx, y = r - cy;
        const double a = cx + x * c + y * s, b = cy - x * s + y * c;
        const double fa = std::floor(a), fb = std::floor(b);
        const int ia = int(fa), ib = int(fb);
        const double ta = a - fa, tb = b - fb;
        double v = 0;
        auto px = [&](int rr, int cc) { return (rr < 0 || cc < 0 || rr >= in.height || cc >= in.width) ? 0.0 : double(in.at(rr, cc)); };
        v = (1 - tb) * ((1 - ta) * px(ib, ia) + ta * px(ib, ia + 1)) + tb * ((1 - ta) * px(ib + 1, ia) + ta * px(ib + 1, ia + 1));
        acc.at(r, col) += float(w * v);
      }
  }

  View node_view(int node) const {
    int i = 0;
    while (i + 1 < info.ntheta && info.ring_offset[std::size_t(i + 1)] <= node) ++i;
    const int j = node - info.ring_offset[std::size_t(i)];
    return View{i * info.dtheta(), j * 2 * kPi / info.ring_nphi[std::size_t(i)]};
  }

  // The aligned scheme: each of the bilinear nodes reconstructed on its own, rotated in
  // plane onto the target's frame, then blended.
  Image aligned(const View& view, bool native, InterpTimes& t) {
    bool beyond = false;
    View h = stored(view, beyond);
    Weights w = stored_weights(h, ViewScheme::bilinear);
    const auto& g = info.geometry;
    const double scale = native ? double(1 << info.levels) : 1.0;
    const double cx = (g.width - 1) / 2.0 / scale, cy = (g.height - 1) / 2.0 / scale;
    Image acc;
    for (int q = 0; q < w.count; ++q) {
      Weights one;
      one.count = 1;
      one.node[0] = w.node[q];
      one.weight[0] = 1.0f;
      one.flags[0] = (beyond && native) ? 1 : 0;
      t.interp_ms += run(one);
      WaveletTimes wt;
      Image im = fwvr->image_from_approximation(out.get(), g, native, &wt);
      t.fwr_ms += wt.fwr_ms;
      t.ifft_ms += wt.ifft_ms;
      if (acc.pixels.empty()) acc = Image(im.width, im.height);
      double psi = inplane_angle(node_view(w.node[q]), h);
      add_rotated(im, (beyond && native) ? -psi : psi, cx, cy, w.weight[q], acc);
    }
    return acc;
  }

  std::vector<std::complex<float>> read(cl_mem buffer, std::size_t offset) {
    std::vector<std::complex<float>> v(std::size_t(info.coef_size) * info.coef_size);
    cl::check(clEnqueueReadBuffer(state().queue.get(), buffer, CL_TRUE, offset, plane_bytes(), v.data(), 0, nullptr, nullptr),
              "clEnqueueReadBuffer(stack)");
    return v;
  }
};

}  // namespace detail

ViewStack::ViewStack(std::unique_ptr<detail::ViewStackImpl> impl) : impl_(std::move(impl)) {}
ViewStack::ViewStack(ViewStack&&) noexcept = default;
ViewStack& ViewStack::operator=(ViewStack&&) noexcept = default;
ViewStack::~ViewStack() = default;
const StackInfo& ViewStack::info() const { return impl_->info; }

ViewStack ViewStack::build(FwvrRenderer& renderer, const Volume& volume, const ImageGeometry& geometry, const StackOptions& options,
                           const Progress& progress) {
  auto t0 = Clock::now();
  auto impl = std::make_unique<detail::ViewStackImpl>();
  impl->renderer = &renderer;
  impl->fwvr = &renderer.internals();
  detail::validate_geometry(geometry);
  auto& info = impl->info;
  info.hemisphere = options.hemisphere;
  info.ntheta = grid_count(90.0, options.dtheta_deg, "--dtheta") * (info.hemisphere ? 1 : 2) + 1;
  info.nphi = grid_count(360.0, options.dphi_deg, "--dphi");
  if (info.nphi < 4) fail(ErrorKind::Usage, "--dphi " + std::to_string(options.dphi_deg) + ": at most 90 degrees (4 azimuths)");
  info.levels = renderer.levels();
  info.wavelet = renderer.wavelet();
  info.geometry = geometry;
  info.slice_size = renderer.slice_size(geometry);
  info.coef_size = info.slice_size >> info.levels;
  impl->fingerprint = volume_fingerprint(volume);
  info.pole_refine = options.pole_refine;
  if (info.pole_refine < 1 || info.pole_refine > 64) fail(ErrorKind::Usage, "--pole-refine " + std::to_string(info.pole_refine) + ": must be 1..64");
  info.layout();
  impl->allocate();
  const int total = info.nodes;
  const int M = info.levels;
  auto& q = impl->state().queue;
  auto& fw = *impl->fwvr;
  int done = 0;
  auto store = [&](int i, int j) {  // C^M of the renderer's pyramid → node (i, j)
    cl_mem src = fw.current_->pyramid.approx[M].get();
    std::size_t offset = std::size_t(info.ring_offset[std::size_t(i)] + j) * impl->plane_bytes();
    cl::check(clEnqueueCopyBuffer(q.get(), src, impl->stack.get(), 0, offset, impl->plane_bytes(), 0, nullptr, nullptr),
              "clEnqueueCopyBuffer(stack)");
    if (progress) progress(++done, total);
  };
  // Mirror nodes: view (π−θ, φ+π) has u reversed and the same v, so its level-0 slice is
  // this one's with the columns flipped (plus the centring phase, view_interp.cl's flag 1):
  // DESIGN.md's identity, exact at level 0. Its FWD then gives the direct level-M
  // coefficients, asymmetry of the level-M grid included, without a slice extraction.
  const int n0 = info.slice_size;
  cl::Mem flipped;
  // Full sphere: rings 0..Nθ/2 (θ ≤ π/2) directly, each with its mirror ring Nθ−1−i.
  const int direct_rings = info.hemisphere ? info.ntheta : (info.ntheta + 1) / 2;
  for (int i = 0; i < direct_rings; ++i) {
    const int np = info.ring_nphi[std::size_t(i)];
    const int partner = info.ntheta - 1 - i;
    const bool mirror_ring = !info.hemisphere && partner != i && np % 2 == 0 && info.ring_nphi[std::size_t(partner)] == np;
    for (int j = 0; j < np; ++j) {
      fw.start(View{i * info.dtheta(), j * 2 * kPi / np}, geometry);
      store(i, j);
      if (!mirror_ring) continue;
      detail::FwvrImpl::Plan& plan = *fw.current_;
      if (!flipped) flipped = create_buffer(impl->state(), CL_MEM_READ_WRITE, std::size_t(n0) * n0 * sizeof(cl_float2), "mirrored slice");
      impl->mirror_columns(plan.c0.get(), n0, flipped.get());
      plan.transform->analyze(flipped.get(), plan.pyramid);
      store(partner, (j + np / 2) % np);
    }
    // An odd azimuth count has no partner at φ + π: the mirror ring is rendered directly.
    if (!info.hemisphere && partner != i && !mirror_ring)
      for (int j = 0; j < np; ++j) {
        fw.start(View{partner * info.dtheta(), j * 2 * kPi / np}, geometry);
        store(partner, j);
      }
  }
  cl::check(clFinish(q.get()), "clFinish(stack)");
  // The renderer's pyramid may now hold a mirror node's coefficients, not its current view's.
  fw.current_ = nullptr;
  fw.accumulated_level_ = -1;
  info.build_ms = ms_since(t0);
  return ViewStack(std::move(impl));
}

void ViewStack::save(const std::string& path) const {
  auto& im = *impl_;
  Header h = header_for(*im.renderer, im.fingerprint);
  h.ntheta = im.info.ntheta;
  h.nphi = im.info.nphi;
  h.pole_refine = im.info.pole_refine;
  h.hemisphere = im.info.hemisphere ? 1 : 0;
  h.slice_size = im.info.slice_size;
  h.coef_size = im.info.coef_size;
  h.width = im.info.geometry.width;
  h.height = im.info.geometry.height;
  h.pixel = im.info.geometry.pixel;
  h.payload_bytes = im.info.bytes;
  std::string header = header_bytes(h);
  std::string payload(im.info.bytes, '\0');
  cl::check(clEnqueueReadBuffer(im.state().queue.get(), im.stack.get(), CL_TRUE, 0, im.info.bytes, payload.data(), 0, nullptr, nullptr),
            "clEnqueueReadBuffer(stack)");
  std::uint32_t crc = crc_of(header, payload.data(), payload.size());
  std::memcpy(header.data() + header.size() - 4, &crc, 4);
  io::write_file_atomic(path, {header, payload});
}

ViewStack ViewStack::load(FwvrRenderer& renderer, const Volume& volume, const std::string& path) {
  // The header from a bounded prefix of a regular file; the payload only once the header's
  // fields are checked and the file's size matches them.
  const std::uint64_t file_size = io::regular_file_size(path);
  std::string file = io::read_prefix(path, 4096);
  if (file.size() < 8 || std::memcmp(file.data(), kMagic, 8) != 0)
    fail(ErrorKind::Data, path + ": not a view-interpolation stack (field 'magic': expected FWVSTACK)");
  Reader r{file, 8, path};
  auto version = r.get<std::uint32_t>("version");
  if (version != kVersion)
    fail(ErrorKind::Data, path + ": field 'version' = " + std::to_string(version) + ", this build reads version " + std::to_string(kVersion));
  auto header_size = r.get<std::uint32_t>("header_bytes");
  Header h;
  for (auto& d : h.dims) d = r.get<std::uint64_t>("dims");
  for (auto& d : h.spacing) d = r.get<double>("spacing");
  h.fingerprint = r.get<std::uint64_t>("fingerprint");
  for (auto& d : h.padded) d = r.get<std::uint64_t>("padded");
  h.pad = r.get<double>("pad");
  h.interp = r.get_text(16, "interp");
  h.deapodize = r.get<std::uint8_t>("deapodize");
  h.prefilter = r.get<std::uint8_t>("prefilter");
  h.wavelet = r.get_text(32, "wavelet");
  h.levels = r.get<std::int32_t>("levels");
  h.ntheta = r.get<std::int32_t>("ntheta");
  h.nphi = r.get<std::int32_t>("nphi");
  h.pole_refine = r.get<std::int32_t>("pole_refine");
  h.hemisphere = r.get<std::int32_t>("hemisphere");
  h.slice_size = r.get<std::int32_t>("slice_size");
  h.coef_size = r.get<std::int32_t>("coef_size");
  h.width = r.get<std::int32_t>("width");
  h.height = r.get<std::int32_t>("height");
  h.pixel = r.get<double>("pixel");
  h.element_type = r.get<std::uint32_t>("element_type");
  h.payload_bytes = r.get<std::uint64_t>("payload_bytes");
  auto crc_stored = r.get<std::uint32_t>("crc32");
  if (header_size != r.pos) fail(ErrorKind::Data, path + ": field 'header_bytes' = " + std::to_string(header_size) + ", expected " + std::to_string(r.pos));
  validation::check_stack_header(path, {h.dims, h.spacing, h.padded, h.pad, h.levels, h.ntheta, h.nphi, h.pole_refine, h.hemisphere,
                                        h.slice_size, h.coef_size, h.width, h.height, h.pixel});
  auto bad = [&](const std::string& field, const std::string& detail) {
    fail(ErrorKind::Data, path + ": field '" + field + "' " + detail);
  };
  if (h.element_type != kComplexFloat32) bad("element_type", "= " + std::to_string(h.element_type) + ", expected 1 (complex float32)");
  if (h.pole_refine < 1 || h.pole_refine > 64) bad("pole_refine", "= " + std::to_string(h.pole_refine) + " is invalid");
  if (h.hemisphere != 0 && h.hemisphere != 1) bad("hemisphere", "= " + std::to_string(h.hemisphere) + ", expected 0 or 1");
  if (h.ntheta < 2 || h.ntheta > 100000 || h.nphi < 4 || h.nphi > 100000) bad("grid", "Nθ × Nφ = " + std::to_string(h.ntheta) + " × " + std::to_string(h.nphi) + " is invalid");
  if (h.coef_size < 1 || h.levels < 1 || h.levels > 8 || h.slice_size != (h.coef_size << h.levels))
    bad("coef_size", "= " + std::to_string(h.coef_size) + " does not match slice_size " + std::to_string(h.slice_size) + " at levels " + std::to_string(h.levels));
  StackInfo shape;
  shape.ntheta = h.ntheta;
  shape.nphi = h.nphi;
  shape.pole_refine = h.pole_refine;
  shape.hemisphere = h.hemisphere != 0;
  shape.layout();
  const std::uint64_t expect_payload = std::uint64_t(shape.nodes) * std::uint64_t(h.coef_size) * std::uint64_t(h.coef_size) * 8u;
  if (h.payload_bytes != expect_payload) bad("payload_bytes", "= " + std::to_string(h.payload_bytes) + ", the grid needs " + std::to_string(expect_payload));
  if (file_size != r.pos + h.payload_bytes)
    fail(ErrorKind::Data, path + ": truncated or padded stack file: " + std::to_string(file_size) + " bytes, header says " +
                              std::to_string(r.pos + h.payload_bytes));
  file = io::read_file(path, file_size);
  if (file.size() != file_size) fail(ErrorKind::Data, path + ": stack file changed while it was read");
  std::string header = file.substr(0, r.pos);
  std::memset(header.data() + header.size() - 4, 0, 4);
  std::uint32_t crc = crc_of(header, file.data() + r.pos, h.payload_bytes);
  if (crc != crc_stored) fail(ErrorKind::Data, path + ": checksum mismatch (field 'crc32'): the file is corrupt or was altered");
  validation::check_stack_payload(path, file.data() + r.pos, h.payload_bytes);

  // Same volume and settings as the renderer?
  Header want = header_for(renderer, volume_fingerprint(volume));
  for (int a = 0; a < 3; ++a) {
    if (h.dims[a] != want.dims[a]) bad("dims", "= " + std::to_string(h.dims[0]) + "x" + std::to_string(h.dims[1]) + "x" + std::to_string(h.dims[2]) + " differs from the volume's");
    if (h.spacing[a] != want.spacing[a]) bad("spacing", "differs from the volume's");
    if (h.padded[a] != want.padded[a]) bad("padded", "= " + std::to_string(h.padded[a]) + " differs from this spectrum's " + std::to_string(want.padded[a]) + " (--pad)");
  }
  if (h.fingerprint != want.fingerprint) bad("fingerprint", "differs: the stack was made from another volume (or other --values)");
  if (h.pad != want.pad) bad("pad", "= " + std::to_string(h.pad) + " differs from --pad " + std::to_string(want.pad));
  if (h.interp != want.interp) bad("interp", "= " + h.interp + " differs from --interp " + want.interp);
  if (h.deapodize != want.deapodize || h.prefilter != want.prefilter) bad("deapodize", "differs from the renderer's setting");
  if (h.wavelet != want.wavelet) bad("wavelet", "= " + h.wavelet + " differs from --wavelet " + want.wavelet);
  if (h.levels != want.levels) bad("levels", "= " + std::to_string(h.levels) + " differs from --levels " + std::to_string(want.levels));
  ImageGeometry g{h.width, h.height, h.pixel};
  if (renderer.slice_size(g) != h.slice_size)
    bad("slice_size", "= " + std::to_string(h.slice_size) + " differs from the renderer's " + std::to_string(renderer.slice_size(g)) + " for this geometry");

  auto impl = std::make_unique<detail::ViewStackImpl>();
  impl->renderer = &renderer;
  impl->fwvr = &renderer.internals();
  auto& info = impl->info;
  info.ntheta = h.ntheta;
  info.nphi = h.nphi;
  info.pole_refine = h.pole_refine;
  info.hemisphere = h.hemisphere != 0;
  info.layout();
  info.slice_size = h.slice_size;
  info.coef_size = h.coef_size;
  info.levels = h.levels;
  info.wavelet = h.wavelet;
  info.geometry = g;
  impl->fingerprint = h.fingerprint;
  impl->allocate();
  cl::check(clEnqueueWriteBuffer(impl->state().queue.get(), impl->stack.get(), CL_TRUE, 0, info.bytes, file.data() + r.pos, 0, nullptr, nullptr),
            "clEnqueueWriteBuffer(stack)");
  ViewStack stack(std::move(impl));
  validation::spot_check_stack(path, stack, renderer);
  return stack;
}

std::vector<std::complex<float>> ViewStack::coefficients(const View& view, ViewScheme scheme) {
  impl_->interpolate(view, scheme == ViewScheme::aligned ? ViewScheme::bilinear : scheme, true);
  return impl_->read(impl_->out.get(), 0);
}

std::vector<std::complex<float>> ViewStack::node(int i, int j) const {
  const auto& info = impl_->info;
  if (i < 0 || i >= info.ntheta || j < 0 || j >= info.ring_nphi[std::size_t(i)]) fail(ErrorKind::Usage, "stack node index out of range");
  return impl_->read(impl_->stack.get(), std::size_t(info.ring_offset[std::size_t(i)] + j) * impl_->plane_bytes());
}

Image ViewStack::render(const View& view, bool native, ViewScheme scheme, InterpTimes* times) {
  return render(view, impl_->info.geometry, native, scheme, times);
}

Image ViewStack::render(const View& view, const ImageGeometry& geometry, bool native, ViewScheme scheme, InterpTimes* times) {
  const auto& g = impl_->info.geometry;
  if (geometry.width != g.width || geometry.height != g.height || geometry.pixel != g.pixel)
    fail(ErrorKind::Usage, "interp: the image geometry " + std::to_string(geometry.width) + "x" + std::to_string(geometry.height) +
                               " at " + std::to_string(geometry.pixel) + " differs from the stack's " + std::to_string(g.width) + "x" +
                               std::to_string(g.height) + " at " + std::to_string(g.pixel) + " (rebuild the stack for it)");
  auto t0 = Clock::now();
  InterpTimes t;
  bool beyond = false;
  impl_->stored(view, beyond);
  Image out;
  if (scheme == ViewScheme::aligned) {
    out = impl_->aligned(view, native, t);
  } else {
    // Hemisphere stacks: native images beyond θ = π/2 are mirrored in the coefficient
    // domain (their pixel grid does not reflect onto itself); full-size ones in the image.
    t.interp_ms = impl_->interpolate(view, scheme, native);
    WaveletTimes w;
    out = impl_->fwvr->image_from_approximation(impl_->out.get(), g, native, &w);
    t.fwr_ms = w.fwr_ms;
    t.ifft_ms = w.ifft_ms;
  }
  if (beyond && !native)
    for (int r = 0; r < out.height; ++r) std::reverse(out.pixels.begin() + std::ptrdiff_t(r) * out.width, out.pixels.begin() + std::ptrdiff_t(r + 1) * out.width);
  t.total_ms = ms_since(t0);
  if (times) *times = t;
  return out;
}

std::vector<OrbitFrame> replay_orbit(ViewStack& stack, FwvrRenderer& renderer, const std::vector<View>& path, bool native,
                                     ViewScheme scheme, const std::function<void(const OrbitFrame&)>& on_frame) {
  if (path.empty()) fail(ErrorKind::Usage, "orbit: empty path");
  std::vector<OrbitFrame> frames;
  const int M = stack.info().levels;
  for (const View& v : path) {
    OrbitFrame f;
    f.view = v;
    f.moving = true;
    f.level = M;
    InterpTimes t;
    f.image = stack.render(v, native, scheme, &t);
    f.ms = t.total_ms;
    if (on_frame) on_frame(f);
    frames.push_back(std::move(f));
  }
  // At rest: the exact Algorithm 2 image, refined level by level.
  const View rest = path.back();
  auto t0 = Clock::now();
  renderer.start(rest, stack.info().geometry);
  double start_ms = ms_since(t0);
  for (int level = M; level >= 0; --level) {
    OrbitFrame f;
    f.view = rest;
    f.moving = false;
    f.level = level;
    auto t1 = Clock::now();
    f.image = renderer.image(level, native);
    f.ms = ms_since(t1) + (level == M ? start_ms : 0.0);
    if (on_frame) on_frame(f);
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace fwvr
