#pragma once

// Reading a task file's YAML with the position of every value, so that each
// error names the file, line, column and key. Internal to the core library.

#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <string>
#include <vector>

namespace rltsc_sim::task_file {

/// One value of the file and where it is: the node, its key path
/// ("reward.product[1].tolerance.bounds") and the file's label.
class At {
 public:
  At(YAML::Node node, std::string key, const std::string* file)
      : node_(node), key_(std::move(key)), file_(file) {}

  [[noreturn]] void fail(const std::string& problem) const;

  bool has(const char* key) const;
  /// The value under `key`; a missing key fails naming it.
  At operator[](const char* key) const;
  At item(std::size_t index) const;
  std::size_t size() const;  ///< of a list; fails on anything else

  /// Fails naming the first key that is none of `allowed`, with the nearest.
  void only_keys(std::initializer_list<const char*> allowed) const;
  /// The one key of `choices` this map has; fails on none or several.
  std::string which(std::initializer_list<const char*> choices) const;

  bool is_map() const { return node_.IsMap(); }
  bool is_list() const { return node_.IsSequence(); }
  bool is_text() const { return node_.IsScalar(); }

  /// A finite number; "pi", "-pi", "2pi", "pi/2", "1.5*pi" are read too,
  /// and with allow_infinite, .inf / -.inf.
  double number(bool allow_infinite = false) const;
  int integer(int low, int high) const;
  bool boolean() const;
  std::string text() const;
  /// A text or a list of texts.
  std::vector<std::string> texts() const;
  /// This value as a one-entry list if it is a single name, else its items.
  std::vector<At> entries() const;
  /// A list of exactly `count` numbers (count 0: any length >= 1).
  std::vector<double> numbers(std::size_t count, bool allow_infinite = false) const;

  const std::string& key() const { return key_; }
  const YAML::Node& node() const { return node_; }
  const std::string& file() const { return *file_; }

 private:
  std::string where() const;

  YAML::Node node_;
  std::string key_;
  const std::string* file_;
};

/// A task file's path for a message: whole, or its last 160 characters.
std::string file_label(const std::string& file);

/// Levenshtein distance, for "did you mean" lists.
std::size_t edit_distance(const std::string& a, const std::string& b);
/// Up to three of `names` nearest to `wanted`, as "a, b, c".
std::string nearest_names(const std::string& wanted, const std::vector<std::string>& names);

}  // namespace rltsc_sim::task_file
