#pragma once

// The binary helpers behind the project's file formats (environment state,
// replay buffer, trainer state): plain values in the machine's byte order,
// and length-prefixed vectors and strings. A length is bounded by the
// reader's `max_size`, so that a corrupt one cannot ask for gigabytes.
// Readers throw std::runtime_error naming `what` (a file or a format).

#include <cstdint>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace rltsc_sim::binary_io {

template <typename T>
void put(std::ostream& out, const T& value) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
T take(std::istream& in, const std::string& what) {
  static_assert(std::is_trivially_copyable_v<T>);
  if constexpr (std::is_same_v<T, bool>) {
    // Any byte but 0 or 1 is not a bool: reading it as one is undefined
    // (found by fuzz_checkpoint).
    const auto byte = take<std::uint8_t>(in, what);
    if (byte > 1)
      throw std::runtime_error(what + " is corrupt: " + std::to_string(byte) +
                               " where a flag (0 or 1) belongs");
    return byte == 1;
  } else {
    T value{};
    in.read(reinterpret_cast<char*>(&value), sizeof(T));
    if (!in) throw std::runtime_error(what + " is truncated");
    return value;
  }
}

template <typename T>
void put_vector(std::ostream& out, const std::vector<T>& values) {
  put<std::uint64_t>(out, values.size());
  out.write(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

/// Bytes from the read position to the end of a seekable stream (files,
/// string streams); -1 for one that cannot tell.
inline std::int64_t bytes_left(std::istream& in) {
  const std::istream::pos_type here = in.tellg();
  if (here == std::istream::pos_type(-1)) return -1;
  in.seekg(0, std::ios::end);
  const std::istream::pos_type end = in.tellg();
  in.seekg(here);
  return end == std::istream::pos_type(-1) ? -1 : static_cast<std::int64_t>(end - here);
}

template <typename T>
std::vector<T> take_vector(std::istream& in, const std::string& what, std::uint64_t max_size) {
  const auto size = take<std::uint64_t>(in, what);
  if (size > max_size) {
    throw std::runtime_error(what + " is corrupt (a length of " + std::to_string(size) + ")");
  }
  // A corrupt length must not allocate what the file does not hold.
  if (const std::int64_t left = bytes_left(in);
      left >= 0 && size * sizeof(T) > static_cast<std::uint64_t>(left)) {
    throw std::runtime_error(what + " is truncated or corrupt (a length of " + std::to_string(size) +
                             " elements, " + std::to_string(left) + " bytes left)");
  }
  std::vector<T> values(size);
  in.read(reinterpret_cast<char*>(values.data()), size * sizeof(T));
  if (!in) throw std::runtime_error(what + " is truncated");
  return values;
}

inline void put_string(std::ostream& out, const std::string& text) {
  put_vector(out, std::vector<char>(text.begin(), text.end()));
}

inline std::string take_string(std::istream& in, const std::string& what, std::uint64_t max_size) {
  const std::vector<char> chars = take_vector<char>(in, what, max_size);
  return std::string(chars.begin(), chars.end());
}

}  // namespace rltsc_sim::binary_io
