// Reading a file a user named, as untrusted input: only a regular file (never a FIFO, a
// device or a directory, which could hang or never end), of bounded size, read whole.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace eyeray::io {

/// The bytes of the regular file at `path` (symbolic links followed), at most `max_bytes` of
/// them. Throws std::runtime_error naming the file: it cannot be opened, is not a regular
/// file, is larger than `max_bytes`, or cannot be read whole.
std::vector<std::uint8_t> read_regular_file(const std::filesystem::path& path, std::uint64_t max_bytes);

}  // namespace eyeray::io
