#include "core/yaml_map.h"

#include <fstream>
#include <sstream>

namespace stagecap {

YamlMap YamlMap::Load(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(fmt::format("{}: cannot open", path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return Parse(ss.str(), path.string());
}

YamlMap YamlMap::Parse(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(fmt::format("{}:{}: {}", source, e.mark.line + 1, e.msg));
  }
  if (!root.IsMap()) throw ConfigError(fmt::format("{}: expected a map of settings", source));
  return YamlMap(root, "", source);
}

YamlMap::YamlMap(const YAML::Node& node, std::string path, std::string source)
    : node_(node), path_(std::move(path)), source_(std::move(source)) {}

YamlMap YamlMap::Map(const std::string& key) {
  used_.insert(key);
  if (!Has(key)) return YamlMap(YAML::Node(YAML::NodeType::Map), KeyPath(key), source_);
  if (!node_[key].IsMap()) Fail(key, "expected a map");
  return YamlMap(node_[key], KeyPath(key), source_);
}

std::vector<YamlMap> YamlMap::Sequence(const std::string& key) {
  used_.insert(key);
  std::vector<YamlMap> out;
  if (!Has(key)) return out;
  if (!node_[key].IsSequence()) Fail(key, "expected a list");
  for (size_t i = 0; i < node_[key].size(); ++i) {
    const YAML::Node item = node_[key][i];
    const std::string item_path = fmt::format("{}[{}]", KeyPath(key), i);
    if (!item.IsMap())
      throw ConfigError(
          fmt::format("{}:{}: {}: expected a map", source_, item.Mark().line + 1, item_path));
    out.emplace_back(item, item_path, source_);
  }
  return out;
}

void YamlMap::Finish() const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    if (!kv.first.IsScalar()) {
      throw ConfigError(fmt::format("{}:{}: {}: a key must be a plain name, not a map or list",
                                    source_, kv.first.Mark().line + 1, path_.empty() ? "(top)" : path_));
    }
    const std::string key = kv.first.as<std::string>();
    if (used_.contains(key)) continue;
    std::string known;
    for (const auto& k : used_) known += (known.empty() ? "" : ", ") + k;
    throw ConfigError(fmt::format("{}:{}: {}: unknown key (known here: {})", source_,
                                  kv.first.Mark().line + 1, KeyPath(key),
                                  known.empty() ? "none" : known));
  }
}

void YamlMap::Fail(const std::string& key, const std::string& message, const YAML::Node& at) const {
  const int line = at.IsDefined() ? at.Mark().line + 1 : node_.Mark().line + 1;
  throw ConfigError(fmt::format("{}:{}: {}: {}", source_, line, KeyPath(key), message));
}

}  // namespace stagecap
