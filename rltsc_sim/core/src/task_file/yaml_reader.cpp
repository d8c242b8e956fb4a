#include "task_file/yaml_reader.h"

#include <algorithm>
#include <cmath>
#include <regex>

#include "rltsc_sim/quote_input.h"
#include "rltsc_sim/task_file.h"

namespace rltsc_sim::task_file {

std::string file_label(const std::string& file) {
  // The end of a long path is the part that tells files apart.
  constexpr std::size_t kShown = 160;
  for (unsigned char c : file) {
    if (c < 0x20 || c == 0x7f) return quote_input(file);
  }
  if (file.size() <= kShown) return "'" + file + "'";
  return "'..." + file.substr(file.size() - kShown) + "'";
}

std::string At::where() const {
  std::string text = "task file " + file_label(*file_);
  const YAML::Mark mark = node_.Mark();
  if (mark.line >= 0)
    text += ", line " + std::to_string(mark.line + 1) + ", column " + std::to_string(mark.column + 1);
  return text;
}

void At::fail(const std::string& problem) const {
  throw TaskFileError(where() + (key_.empty() ? "" : ", key '" + key_ + "'") + ": " + problem);
}

// Lookups go through a const node: yaml-cpp's non-const operator[] adds the key.
bool At::has(const char* key) const {
  const YAML::Node& node = node_;
  return node.IsMap() && node[key];
}

At At::operator[](const char* key) const {
  if (!node_.IsMap()) fail("must be a map with the key '" + std::string(key) + "'");
  const YAML::Node& node = node_;
  const YAML::Node child = node[key];
  if (!child) fail("the key '" + std::string(key) + "' is missing");
  return At(child, key_.empty() ? key : key_ + "." + key, file_);
}

At At::item(std::size_t index) const {
  const YAML::Node& node = node_;
  return At(node[index], key_ + "[" + std::to_string(index) + "]", file_);
}

std::size_t At::size() const {
  if (!node_.IsSequence()) fail("must be a list");
  return node_.size();
}

void At::only_keys(std::initializer_list<const char*> allowed) const {
  if (!node_.IsMap()) fail("must be a map");
  const std::vector<std::string> names(allowed.begin(), allowed.end());
  for (const auto& entry : node_) {
    if (!entry.first.IsScalar()) At(entry.first, key_, file_).fail("a key must be a name");
    const std::string key = entry.first.Scalar();
    if (std::find(names.begin(), names.end(), key) == names.end()) {
      At(entry.first, key_.empty() ? key : key_ + "." + key, file_)
          .fail("unknown key " + quote_input(key) + " (nearest: " + nearest_names(key, names) + ")");
    }
  }
}

std::string At::which(std::initializer_list<const char*> choices) const {
  if (!node_.IsMap()) fail("must be a map");
  std::string found, all;
  for (const char* choice : choices) {
    all += (all.empty() ? "" : ", ") + std::string(choice);
    if (!has(choice)) continue;
    if (!found.empty()) fail("has both '" + found + "' and '" + choice + "'; give one");
    found = choice;
  }
  if (found.empty()) fail("needs one of: " + all);
  return found;
}

double At::number(bool allow_infinite) const {
  if (!node_.IsScalar()) fail("must be a number");
  const std::string text = node_.Scalar();
  double value = NAN;
  static const std::regex pi_form(
      R"(^\s*([+-]?)\s*(\d+(?:\.\d*)?|\.\d+)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$)");
  std::smatch match;
  if (std::regex_match(text, match, pi_form)) {
    value = M_PI;
    if (match[2].matched) value = std::stod(match[2].str()) * M_PI;
    if (match[3].matched) value /= std::stod(match[3].str());
    if (match[1].str() == "-") value = -value;
  } else if (text == ".nan" || text == ".NaN" || text == ".NAN") {
    fail("NaN is not allowed");
  } else if (text == ".inf" || text == "+.inf" || text == "inf" || text == "+inf") {
    value = INFINITY;
  } else if (text == "-.inf" || text == "-inf") {
    value = -INFINITY;
  } else {
    std::size_t used = 0;
    try {
      value = std::stod(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || text.find_first_not_of(" \t", used) != std::string::npos || std::isinf(value))
      fail(quote_input(text) + " is not a number");
  }
  if (std::isnan(value)) fail("NaN is not allowed");
  if (std::isinf(value) && !allow_infinite) fail("must be finite");
  return value;
}

int At::integer(int low, int high) const {
  const double value = number();
  if (value != std::floor(value)) fail(node_.Scalar() + " is not a whole number");
  if (value < low || value > high)
    fail(node_.Scalar() + " is not in [" + std::to_string(low) + ", " + std::to_string(high) + "]");
  return static_cast<int>(value);
}

bool At::boolean() const {
  if (node_.IsScalar()) {
    const std::string text = node_.Scalar();
    if (text == "true" || text == "True" || text == "yes") return true;
    if (text == "false" || text == "False" || text == "no") return false;
  }
  fail("must be true or false");
}

std::string At::text() const {
  if (!node_.IsScalar() || node_.Scalar().empty()) fail("must be a name or text");
  return node_.Scalar();
}

std::vector<std::string> At::texts() const {
  std::vector<std::string> out;
  for (const At& entry : entries()) out.push_back(entry.text());
  return out;
}

std::vector<At> At::entries() const {
  if (node_.IsScalar()) return {*this};
  if (!node_.IsSequence() || node_.size() == 0) fail("must be a name or a list of names");
  std::vector<At> out;
  for (std::size_t i = 0; i < node_.size(); ++i) out.push_back(item(i));
  return out;
}

std::vector<double> At::numbers(std::size_t count, bool allow_infinite) const {
  if (!node_.IsSequence()) fail("must be a list of numbers");
  if (count > 0 && node_.size() != count)
    fail("must be a list of " + std::to_string(count) + " numbers, not " + std::to_string(node_.size()));
  if (node_.size() == 0) fail("must not be empty");
  std::vector<double> out;
  for (std::size_t i = 0; i < node_.size(); ++i) out.push_back(item(i).number(allow_infinite));
  return out;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string nearest_names(const std::string& wanted, const std::vector<std::string>& names) {
  if (names.empty()) return "none";
  std::vector<std::pair<std::size_t, std::string>> ranked;
  for (const std::string& name : names) ranked.emplace_back(edit_distance(wanted.substr(0, 200), name), name);
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::string out;
  for (std::size_t i = 0; i < ranked.size() && i < 3; ++i) out += (i ? ", " : "") + ranked[i].second;
  return out;
}

}  // namespace rltsc_sim::task_file
