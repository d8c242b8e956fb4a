#pragma once

// What every fuzz target shares: a scratch folder of its own (the code
// under test reads paths, so inputs are written to files there), quiet
// logs, and the reader of length-prefixed records.

#include <ros/console.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace rltsc_fuzz {

/// $TMPDIR (or /tmp)/rltsc_fuzz_<target>_<pid>, created on first use.
inline std::filesystem::path scratch_dir(const std::string& target) {
  const char* tmp = std::getenv("TMPDIR");
  std::filesystem::path dir = std::filesystem::path(tmp && *tmp ? tmp : "/tmp") /
                              ("rltsc_fuzz_" + target + "_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

inline void write_file(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

inline std::vector<std::uint8_t> read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)), {});
}

/// The errors the code under test logs are expected here: only fatal ones print.
inline void quiet_ros_logs() {
  if (ros::console::set_logger_level(ROSCONSOLE_DEFAULT_NAME, ros::console::levels::Fatal))
    ros::console::notifyLoggerLevelsChanged();
}

/// Reads an input as records: one tag byte, a 16-bit little-endian length,
/// then that many bytes (cut short at the input's end).
class Records {
 public:
  Records(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool next(std::uint8_t& tag, const std::uint8_t*& bytes, std::size_t& length) {
    if (at_ + 3 > size_) return false;
    tag = data_[at_];
    length = data_[at_ + 1] | (data_[at_ + 2] << 8);
    at_ += 3;
    if (length > size_ - at_) length = size_ - at_;
    bytes = data_ + at_;
    at_ += length;
    return true;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_, at_ = 0;
};

}  // namespace rltsc_fuzz
