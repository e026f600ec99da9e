#include "pipeline/accuracy_model.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>
#include <tuple>
#include <utility>

#include "base/cache_file.hpp"
#include "base/crc32.hpp"
#include "fwvr/partition.hpp"
#include "pipeline/spectrum.hpp"

namespace fwvr::detail {

MassProfile mass_profile(const Volume& volume, const std::array<std::size_t, 3>& offset,
                         const std::array<std::size_t, 3>& box, const SpectrumPartition* partition) {
  MassProfile m;
  for (int a = 0; a < 3; ++a) m[a].assign(box[a], 0.0);
  const long nx = long(box[0]), ny = long(box[1]), nz = long(box[2]);
  const long vx = long(volume.dims[0]), vy = long(volume.dims[1]), oz = long(offset[2]);
  // The box planes held here: all, or those of a slab input's planes.
  const bool slab = partition && partition->slab_input;
  const PlaneRange held = partition_planes(volume.dims[2], partition);
  const long k_begin = std::clamp(long(held.begin) - oz, 0L, nz), k_end = std::clamp(long(held.end) - oz, 0L, nz);
#pragma omp parallel
  {
    std::vector<double> mx(box[0], 0.0), my(box[1], 0.0);
#pragma omp for schedule(static)
    for (long k = k_begin; k < k_end; ++k) {
      double plane = 0;
      for (long j = 0; j < ny; ++j) {
        const float* line =
            volume.data() + long(offset[0]) + vx * (long(offset[1]) + j + vy * (oz + k - long(held.begin)));
        // The row's sum in a few partial sums (the simd reduction), so the loop vectorises: the
        // profile feeds an error estimate, where the order of a double sum does not show.
        double row = 0;
        double* column = mx.data();
#pragma omp simd reduction(+ : row)
        for (long i = 0; i < nx; ++i) {
          const double v = std::fabs(double(line[i]));
          column[i] += v;
          row += v;
        }
        my[std::size_t(j)] += row;
        plane += row;
      }
      m[2][std::size_t(k)] = plane;
    }
#pragma omp critical
    for (int a = 0; a < 2; ++a)
      for (std::size_t i = 0; i < box[a]; ++i) m[a][i] += (a == 0 ? mx : my)[i];
  }
  if (slab) {
    std::vector<double> all;
    for (const auto& axis : m) all.insert(all.end(), axis.begin(), axis.end());
    partition->all_reduce(all.data(), all.size(), SpectrumPartition::Reduce::sum);
    std::size_t at = 0;
    for (auto& axis : m)
      for (double& v : axis) v = all[at++];
  }
  return m;
}

TransformTable::TransformTable(const KernelFunction& kernel)
    : kernel_(std::int32_t(kernel.kernel)), width_(std::int32_t(kernel.width)), beta_(kernel.beta) {
  const int n = int(kMax * kPerUnit) + 4;
  // kernel.transform(ξ) at every table point ξ = (i − 1)/kPerUnit, by the grid quadrature.
  values_ = kernel.transform_grid(-1.0 / kPerUnit, 1.0 / kPerUnit, std::size_t(n));
}

double TransformTable::operator()(double xi) const {
  double x = std::fabs(xi) * kPerUnit + 1.0;        // index into values_ (one point below 0)
  if (x >= double(values_.size() - 2)) return 0.0;  // beyond the copies the model counts
  const std::size_t i = std::size_t(x);
  const double t = x - double(i);
  // Catmull–Rom through values_[i-1 .. i+2]; values_[0] is φ̂(-1/256) = φ̂(1/256).
  const double a = i == 0 ? values_[2] : values_[i - 1], b = values_[i], c = values_[i + 1], d = values_[i + 2];
  return b + 0.5 * t * (c - a + t * (2.0 * a - 5.0 * b + 4.0 * c - d + t * (3.0 * (b - c) + d - a)));
}

namespace {
// Cache file: magic, the header (what the table is of), the values (native doubles), and a
// CRC-32 of header and values. The file name says the same (transform_table_file), but a
// name is no proof: the header is checked against the kernel asking.
constexpr char kTableMagic[8] = {'F', 'W', 'V', 'R', 'T', 'T', '2', '\0'};
// Bump when the quadrature or the tabulation changes: old files then go unused.
constexpr std::int32_t kTableLayout = 2;
constexpr std::size_t kMaxTableBytes = 1 << 20;

struct TableHeader {
  std::int32_t layout, kernel, width, pad;
  double beta, start, step;
  std::uint64_t count;
};
static_assert(sizeof(TableHeader) == 48, "the header is written as it is laid out in memory");
}  // namespace

std::string TransformTable::serialise() const {
  const TableHeader h{kTableLayout, kernel_, width_, 0, beta_, -1.0 / kPerUnit, 1.0 / kPerUnit, values_.size()};
  std::string body(reinterpret_cast<const char*>(&h), sizeof h);
  body.append(reinterpret_cast<const char*>(values_.data()), values_.size() * sizeof(double));
  const std::uint32_t crc = base::crc32_update(0, body.data(), body.size());
  return std::string(kTableMagic, sizeof kTableMagic) + body + std::string(reinterpret_cast<const char*>(&crc), 4);
}

std::optional<TransformTable> TransformTable::deserialise(const std::string& bytes, const KernelFunction& kernel) {
  const std::size_t expected = std::size_t(kMax * kPerUnit) + 4;
  const std::size_t body = sizeof(TableHeader) + expected * sizeof(double);
  if (bytes.size() != sizeof kTableMagic + body + sizeof(std::uint32_t) ||
      bytes.compare(0, sizeof kTableMagic, std::string(kTableMagic, sizeof kTableMagic)) != 0)
    return std::nullopt;
  std::uint32_t crc = 0;
  std::memcpy(&crc, bytes.data() + sizeof kTableMagic + body, sizeof crc);
  if (crc != base::crc32_update(0, bytes.data() + sizeof kTableMagic, body)) return std::nullopt;
  TableHeader h{};
  std::memcpy(&h, bytes.data() + sizeof kTableMagic, sizeof h);
  // Exactly this kernel (β compared bit for bit, as the file name writes it) on this grid.
  if (h.layout != kTableLayout || h.kernel != std::int32_t(kernel.kernel) || h.width != std::int32_t(kernel.width) ||
      std::memcmp(&h.beta, &kernel.beta, sizeof(double)) != 0 || h.start != -1.0 / kPerUnit ||
      h.step != 1.0 / kPerUnit || h.count != expected)
    return std::nullopt;
  TransformTable t;
  t.kernel_ = h.kernel;
  t.width_ = h.width;
  t.beta_ = h.beta;
  t.values_.resize(expected);
  std::memcpy(t.values_.data(), bytes.data() + sizeof kTableMagic + sizeof h, expected * sizeof(double));
  for (double v : t.values_)
    if (!std::isfinite(v)) return std::nullopt;
  return t;
}

std::string transform_table_file(const KernelFunction& kernel) {
  std::ostringstream name;
  name << "transform-" << spectrum_kernel_name(kernel.kernel) << "-" << std::hexfloat << kernel.beta << "-w"
       << kernel.width << "-v" << kTableLayout << ".table";
  return base::cache_file_name(name.str());
}

const TransformTable& transform_table(const KernelFunction& kernel) {
  static std::mutex mutex;
  static std::map<std::tuple<int, int, double>, TransformTable> tables;  // node-based: references stay valid
  const auto key = std::make_tuple(int(kernel.kernel), int(kernel.width), kernel.beta);
  {
    std::lock_guard lock(mutex);
    if (auto it = tables.find(key); it != tables.end()) return it->second;
  }
  // Read or built outside the lock, so the planner's cases make their tables in parallel; a
  // table two threads made at once is deterministic, and the first one stored is kept.
  const std::string dir = base::cache_dir();
  const std::string path = dir.empty() ? std::string() : dir + "/" + transform_table_file(kernel);
  std::optional<TransformTable> cached;
  if (!path.empty()) cached = TransformTable::deserialise(base::read_cache_file(path, kMaxTableBytes), kernel);
  TransformTable made = cached ? std::move(*cached) : TransformTable(kernel);
  if (!cached && !path.empty()) base::write_cache_file(dir, path, made.serialise());
  std::lock_guard lock(mutex);
  return tables.emplace(key, std::move(made)).first->second;
}

AxisFactors axis_factors(const KernelFunction& kernel, std::size_t n, std::size_t p, bool deapodize, bool prefilter) {
  const TransformTable& phi = transform_table(kernel);
  const AxisLayout axis = axis_layout(n, p);
  AxisFactors f;
  f.copies.resize(n);
  f.apod.resize(n);
  // Positions i and n-1-i are ±x exactly, and φ̂ and the pre-weight are even: each pair's
  // factors are computed once, the pair (φ̂(ξ+k), φ̂(ξ-k)) summed first so that the sum is
  // the mirror's to the bit.
  for (std::size_t i = 0; i < (n + 1) / 2; ++i) {
    const double xi = axis.position(long(i)) / double(p);
    const double centre = phi(xi);
    const double w = deapodize ? 1.0 / centre : kernel.pre_weight(xi, false, prefilter);
    double signed_sum = 0, squares = 0;
    for (int k = 1; k <= 8; ++k) {
      const double a = phi(xi + k), b = phi(xi - k);
      signed_sum += a + b;
      squares += a * a + b * b;
    }
    const double c = std::fabs(w) * std::max(std::fabs(signed_sum), std::sqrt(squares));
    f.copies[i] = f.copies[n - 1 - i] = c * c;
    const double s = deapodize ? 0.0 : w * centre - 1.0;
    f.apod[i] = f.apod[n - 1 - i] = s * s;
  }
  return f;
}

AxisError axis_error(const AxisFactors& f, const std::vector<double>& mass) {
  double total = 0, copies = 0, apod = 0;
  for (std::size_t i = 0; i < mass.size(); ++i) {
    const double m = mass[i];
    if (m == 0) continue;
    total += m;
    copies += m * f.copies[i];
    apod += m * f.apod[i];
  }
  if (total == 0) return {};
  return {std::sqrt(copies / total), std::sqrt(apod / total)};
}

double combine_axes(const std::array<AxisError, 3>& axes) {
  double apod = 0, copies = 0;
  for (const auto& a : axes) {
    apod += a.apodisation;
    copies += a.copies * a.copies;
  }
  return apod + std::sqrt(copies);
}

double rounding_error(Precision precision, const std::array<std::size_t, 3>& padded, int slice_size) {
  const double u = std::ldexp(1.0, -24);
  const double points3 = double(padded[0]) * double(padded[1]) * double(padded[2]);
  const double points2 = double(slice_size) * double(slice_size);
  double e = 2.0 * u * std::sqrt(std::log2(points3) + std::log2(std::max(points2, 2.0)));
  // int16: re and im rounded to half an LSB of the block's scale, and a block's largest bin
  // (which sets the scale) exceeds its typical one: two LSBs of the scale.
  if (precision == Precision::int16) e += 2.0 / 32767.0;
  return e;
}

}  // namespace fwvr::detail
