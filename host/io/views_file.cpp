#include <string>
#include <vector>

#include "base/bounded_read.hpp"
#include "base/messages.hpp"
#include "base/text.hpp"
#include "fwvr/error.hpp"
#include "fwvr/io.hpp"
#include "fwvr/validation.hpp"

using namespace fwvr::base;  // the readers' bounded reads, messages and parsers

namespace fwvr {

std::vector<ViewAngles> read_views_file(const std::string& path, std::size_t max_views) {
  constexpr std::size_t kMaxLineBytes = 4096;
  std::vector<ViewAngles> views;
  int number = 0;
  for (std::string line : base::read_lines(path, max_views, kMaxLineBytes)) {
    ++number;
    if (auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    const auto tokens = base::split_ws(line);
    if (tokens.empty()) continue;
    const std::string where = path + ":" + std::to_string(number) + ": ";
    ViewAngles v;
    if (tokens.size() != 2 || !base::parse_double(tokens[0], v.theta_deg) || !base::parse_double(tokens[1], v.phi_deg))
      fail(ErrorKind::Data, where + base::quote(line) + ": expected two angles 'theta phi' in degrees");
    validation::check_range(v.theta_deg, 0, 180, where + "theta", ErrorKind::Data);
    validation::check_range(v.phi_deg, -1e6, 1e6, where + "phi", ErrorKind::Data);
    views.push_back(v);
  }
  if (views.empty()) fail(ErrorKind::Data, path + ": no views in file");
  return views;
}

}  // namespace fwvr
