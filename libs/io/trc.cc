#include "io/trc.h"

#include <charconv>
#include <cmath>
#include <fstream>

#include <fmt/format.h>

namespace stagecap {
namespace {

std::vector<std::string> SplitTabs(const std::string& line, bool keep_empty) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t end = line.find('\t', start);
    std::string cell =
        line.substr(start, end == std::string::npos ? std::string::npos : end - start);
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    if (keep_empty || !cell.empty()) out.push_back(cell);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

std::optional<double> ParseDouble(const std::string& s) {
  if (s.empty()) return std::nullopt;
  double v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

}  // namespace

int TrcData::MarkerIndex(const std::string& name) const {
  for (size_t i = 0; i < marker_names.size(); ++i) {
    if (marker_names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

TrcData ReadTrc(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(fmt::format("{}: cannot open .trc file", path.string()));
  auto fail = [&](int line, const std::string& msg) {
    throw FormatError(fmt::format("{}:{}: {}", path.string(), line, msg));
  };
  std::vector<std::string> header(5);
  for (int i = 0; i < 5; ++i) {
    if (!std::getline(in, header[i])) fail(i + 1, "truncated header (a .trc has 5 header lines)");
  }
  if (header[0].rfind("PathFileType", 0) != 0) fail(1, "not a .trc file (expected 'PathFileType')");

  const auto keys = SplitTabs(header[1], false);
  const auto values = SplitTabs(header[2], false);
  if (keys.size() != values.size()) fail(3, "header values do not match header names");
  TrcData data;
  int num_markers = -1;
  double scale = 1.0;
  for (size_t i = 0; i < keys.size(); ++i) {
    if (keys[i] == "DataRate") data.data_rate_hz = ParseDouble(values[i]).value_or(0);
    if (keys[i] == "NumMarkers") {
      const double n = ParseDouble(values[i]).value_or(-1);
      num_markers = n >= 0 && n <= 1e6 && n == std::floor(n) ? static_cast<int>(n) : -2;
    }
    if (keys[i] == "Units") {
      if (values[i] == "mm") {
        scale = 1e-3;
      } else if (values[i] == "cm") {
        scale = 1e-2;
      } else if (values[i] != "m") {
        fail(3, fmt::format("unknown units '{}' (expected m, cm or mm)", values[i]));
      }
    }
  }
  const auto names = SplitTabs(header[3], false);
  if (names.size() < 3 || names[0] != "Frame#" || names[1] != "Time") {
    fail(4, "expected 'Frame#', 'Time' and marker names");
  }
  data.marker_names.assign(names.begin() + 2, names.end());
  if (num_markers == -2) fail(3, "NumMarkers must be a whole number of markers");
  if (num_markers >= 0 && num_markers != static_cast<int>(data.marker_names.size())) {
    fail(4, fmt::format("NumMarkers is {} but {} marker names are listed", num_markers,
                        data.marker_names.size()));
  }
  const size_t expected_cells = 2 + 3 * data.marker_names.size();
  std::string line;
  int line_number = 5;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = SplitTabs(line, true);
    if (cells.size() < expected_cells) {
      fail(line_number, fmt::format("expected {} columns, got {}", expected_cells, cells.size()));
    }
    const auto frame = ParseDouble(cells[0]);
    const auto time = ParseDouble(cells[1]);
    if (!frame || !time) fail(line_number, "Frame# and Time must be numbers");
    if (!(*frame >= 0 && *frame <= 1e9) || *frame != std::floor(*frame))
      fail(line_number, fmt::format("Frame# must be a whole number in 0..1e9, got {}", *frame));
    data.frame_numbers.push_back(static_cast<int>(*frame));
    data.times_s.push_back(*time);
    std::vector<std::optional<Eigen::Vector3d>> row;
    for (size_t m = 0; m < data.marker_names.size(); ++m) {
      const auto x = ParseDouble(cells[2 + 3 * m]);
      const auto y = ParseDouble(cells[3 + 3 * m]);
      const auto z = ParseDouble(cells[4 + 3 * m]);
      const bool blank =
          cells[2 + 3 * m].empty() && cells[3 + 3 * m].empty() && cells[4 + 3 * m].empty();
      if (blank || (x && y && z && (std::isnan(*x) || std::isnan(*y) || std::isnan(*z)))) {
        row.emplace_back(std::nullopt);
      } else if (x && y && z) {
        row.emplace_back(Eigen::Vector3d(*x, *y, *z) * scale);
      } else {
        fail(line_number, fmt::format("marker '{}': not a number", data.marker_names[m]));
      }
    }
    data.positions.push_back(std::move(row));
  }
  if (data.positions.empty()) fail(line_number, "no data rows");
  return data;
}

}  // namespace stagecap
