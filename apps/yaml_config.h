#pragma once
// YAML <-> config structs through their VisitFields (s2d/core/config.h).
// Unknown keys are an error naming the file and the key path; `extends:`
// builds a file on a base file.
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "s2d/core/error.h"

namespace s2d::app {

template <class T>
constexpr bool IsConfigStruct() {
  return std::is_class_v<T> && !std::is_same_v<T, std::string> &&
         !std::is_same_v<T, std::vector<int>> && !std::is_same_v<T, std::vector<double>> &&
         !std::is_same_v<T, std::vector<std::string>>;
}

class YamlReader {
 public:
  YamlReader(const YAML::Node& node, std::string where) : node_(node), where_(std::move(where)) {}

  template <class T>
  void operator()(const char* name, T& field) {
    known_.insert(name);
    const YAML::Node child = node_[name];
    if (!child) return;
    const std::string path = where_ + "." + name;
    if constexpr (IsConfigStruct<T>()) {
      if (!child.IsMap()) throw Error(path + ": expected a map");
      YamlReader sub(child, path);
      field.VisitFields(sub);
      sub.RejectUnknownKeys();
    } else {
      try {
        field = child.as<T>();
      } catch (const YAML::Exception&) {
        std::ostringstream s;
        s << child;
        throw Error(path + ": cannot read '" + s.str() + "' as " + TypeName<T>());
      }
    }
  }

  // A top-level key that is not a field (`extends`).
  void Allow(const std::string& key) { known_.insert(key); }

  void RejectUnknownKeys() const {
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      if (!known_.count(key)) throw Error(where_ + ": unknown key '" + key + "'");
    }
  }

 private:
  template <class T>
  static const char* TypeName() {
    if constexpr (std::is_same_v<T, bool>) return "a boolean";
    if constexpr (std::is_same_v<T, int> || std::is_same_v<T, uint64_t>) return "an integer";
    if constexpr (std::is_same_v<T, double>) return "a number";
    if constexpr (std::is_same_v<T, std::string>) return "a string";
    return "a list";
  }
  YAML::Node node_;
  std::string where_;
  std::set<std::string> known_;
};

class YamlWriter {
 public:
  explicit YamlWriter(YAML::Emitter& out) : out_(out) {}
  template <class T>
  void operator()(const char* name, T& field) {
    out_ << YAML::Key << name << YAML::Value;
    if constexpr (IsConfigStruct<T>()) {
      out_ << YAML::BeginMap;
      YamlWriter sub(out_);
      field.VisitFields(sub);
      out_ << YAML::EndMap;
    } else if constexpr (std::is_same_v<T, std::vector<int>> ||
                         std::is_same_v<T, std::vector<std::string>>) {
      out_ << YAML::Flow << field;
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      out_ << YAML::Flow << YAML::BeginSeq;
      for (double v : field) out_ << Shortest(v);
      out_ << YAML::EndSeq;
    } else if constexpr (std::is_same_v<T, double>) {
      out_ << Shortest(field);
    } else {
      out_ << field;
    }
  }

 private:
  // The shortest text that reads back as the same double: 0.05, not
  // yaml-cpp's 17 digits (0.050000000000000003).
  static std::string Shortest(double v) {
    char buf[32];
    const auto end = std::to_chars(buf, buf + sizeof buf, v).ptr;
    return std::string(buf, end);
  }

  YAML::Emitter& out_;
};

namespace internal {

// Applies the keys of the YAML file at `path` to `config`, after those of the
// file named by its `extends:` key (relative to `path`'s folder), so that a
// recipe can be written as its differences from a base. `depth` bounds a chain
// of extends, which also stops a cycle.
template <class Config>
void ApplyYamlFile(const std::string& path, Config& config, int depth) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw Error(path + ": cannot open config file");
  } catch (const YAML::Exception& e) {
    throw Error(path + ": invalid YAML: " + e.what());
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw Error(path + ": expected a map of config keys at the top level");
  if (const YAML::Node base = root["extends"]) {
    if (!base.IsScalar()) throw Error(path + ".extends: expected the path of a config file");
    constexpr int kMaxDepth = 16;
    if (depth >= kMaxDepth) {
      throw Error(path + ".extends: more than " + std::to_string(kMaxDepth) +
                  " files deep (does a file extend itself?)");
    }
    std::filesystem::path base_path = base.as<std::string>();
    if (base_path.is_relative()) base_path = std::filesystem::path(path).parent_path() / base_path;
    ApplyYamlFile(base_path.lexically_normal().string(), config, depth + 1);
  }
  YamlReader reader(root, path);
  config.VisitFields(reader);
  reader.Allow("extends");
  reader.RejectUnknownKeys();
}

}  // namespace internal

// Overwrites the fields of `config` present in the YAML file at `path` (and in
// the files it extends: `extends: base.yaml`, relative to `path`, is applied
// first, then `path`'s own keys; nested maps merge key by key). Throws
// s2d::Error "<path>: ..." on a missing file, bad YAML, unknown key or wrong
// type, naming the file that has it. Calls config.Check() once, at the end.
template <class Config>
void LoadYamlConfig(const std::string& path, Config& config) {
  internal::ApplyYamlFile(path, config, 0);
  try {
    config.Check();
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
}

template <class Config>
std::string ConfigToYaml(const Config& config) {
  Config copy = config;
  YAML::Emitter out;
  out << YAML::BeginMap;
  YamlWriter writer(out);
  copy.VisitFields(writer);
  out << YAML::EndMap;
  return out.c_str();
}

// Prints "# effective <what> config", the YAML and a blank line that ends the
// block to stdout, so that a run can be reproduced from its log
// (docs/architecture.md).
template <class Config>
void PrintEffectiveConfig(const std::string& what, const Config& config) {
  std::printf("# effective %s config\n%s\n\n", what.c_str(), ConfigToYaml(config).c_str());
}

}  // namespace s2d::app
