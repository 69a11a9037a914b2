// Writing files so that no partial file is ever left under the final name: the content goes
// to a temporary file in the same directory, which is renamed over the target when complete.
// Safe in shared directories: a temporary is created exclusively and never follows a link.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace eyeray::io {

/// Calls `write` with a stream to the content, writes it to a temporary file next to `path`
/// (created exclusively, never through a symbolic link), then renames it to `path`. On any
/// failure (including an exception from `write`) no temporary file is left and the exception
/// propagates; `path` is then untouched. Creates missing parent directories.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write);

void write_text_atomically(const std::filesystem::path& path, std::string_view text);

/// Creates `path` with `bytes`, exclusively and never through a link (O_CREAT | O_EXCL |
/// O_NOFOLLOW): false when a file or link already has the name. Throws on any other failure,
/// leaving no file behind.
bool create_file_exclusively(const std::filesystem::path& path, std::string_view bytes);

}  // namespace eyeray::io
