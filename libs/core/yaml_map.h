#pragma once
// Strict reading of YAML configuration (scenarios, studio configs): every key
// a reader does not consume is an error, so typos are never silently ignored.
// Errors are ConfigError naming the file, the key path and the line, e.g.
//   "stage_lights.yaml:12: cameras.ring.radus: unknown key (known: radius_m, height_m, ...)".
//
//   YamlMap root = YamlMap::Load(path);
//   YamlMap cams = root.Map("cameras");
//   int n = cams.Get("count", 4);
//   cams.Finish();  // throws on unknown keys under cameras
//   root.Finish();

#include <filesystem>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace stagecap {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class YamlMap {
 public:
  // Throws ConfigError when the file is missing or not YAML.
  static YamlMap Load(const std::filesystem::path& path);
  static YamlMap Parse(const std::string& text, const std::string& source);
  YamlMap(const YAML::Node& node, std::string path, std::string source);

  bool Has(const std::string& key) const { return node_[key].IsDefined() && !node_[key].IsNull(); }

  template <typename T>
  T Get(const std::string& key, const T& default_value) {
    used_.insert(key);
    if (!Has(key)) return default_value;
    return Convert<T>(node_[key], key);
  }
  template <typename T>
  T Required(const std::string& key) {
    used_.insert(key);
    if (!Has(key)) Fail(key, "missing required key", node_);
    return Convert<T>(node_[key], key);
  }
  // A nested map (an empty one when absent).
  YamlMap Map(const std::string& key);
  // A sequence of maps (empty when absent).
  std::vector<YamlMap> Sequence(const std::string& key);
  // Throws ConfigError for keys never asked for.
  void Finish() const;

  [[noreturn]] void Fail(const std::string& key, const std::string& message) const {
    Fail(key, message, node_[key]);
  }
  const std::string& path() const { return path_; }
  const std::string& source() const { return source_; }

 private:
  [[noreturn]] void Fail(const std::string& key, const std::string& message,
                         const YAML::Node& at) const;
  std::string KeyPath(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  template <typename T>
  T Convert(const YAML::Node& n, const std::string& key) const {
    try {
      return n.as<T>();
    } catch (const YAML::Exception&) {
      Fail(key, fmt::format("cannot read '{}' as {}", YAML::Dump(n), TypeName<T>()), n);
    }
  }
  template <typename T>
  static const char* TypeName() {
    if constexpr (std::is_same_v<T, bool>)
      return "true/false";
    else if constexpr (std::is_integral_v<T>)
      return "an integer";
    else if constexpr (std::is_floating_point_v<T>)
      return "a number";
    else if constexpr (std::is_same_v<T, std::string>)
      return "a string";
    else
      return "the expected type (a list of numbers?)";
  }

  YAML::Node node_;
  std::string path_;
  std::string source_;
  std::set<std::string> used_;
};

}  // namespace stagecap
