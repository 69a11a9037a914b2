// Writing files so that no partial file is ever left under the final name: the content goes
// to a temporary file in the same directory, which is renamed over the target when complete.
// Safe in shared directories: a temporary is created exclusively and never follows a link.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>
#include <string_view>

namespace eyeray::io {

/// Where an atomic write goes: a file's path, and whether its directory may be reached through
/// a symbolic link. A path converts implicitly: the directory a user names (`-o out`) may well
/// be a link, and is followed. `in_own_directory` is for files in the directories eyeray makes
/// inside an output (a dataset's `images/`): there a link planted in the directory's place is
/// refused, never followed, so no file is written outside the output.
class WriteTarget {
 public:
  WriteTarget(std::filesystem::path path) : path_(std::move(path)) {}  // NOLINT: implicit by design
  WriteTarget(const char* path) : path_(path) {}                        // NOLINT
  WriteTarget(const std::string& path) : path_(path) {}                 // NOLINT
  static WriteTarget in_own_directory(std::filesystem::path path) {
    WriteTarget t(std::move(path));
    t.directory_may_be_link_ = false;
    return t;
  }
  const std::filesystem::path& path() const { return path_; }
  bool directory_may_be_link() const { return directory_may_be_link_; }

 private:
  std::filesystem::path path_;
  bool directory_may_be_link_ = true;
};

/// Calls `write` with a stream to the content, writes it to a temporary file next to the
/// target (created exclusively, never through a symbolic link), then renames it over the
/// target. The directory is opened once and both steps happen in it (openat, renameat), so a
/// link swapped in for the directory meanwhile cannot redirect the rename. On any failure
/// (including an exception from `write`) no temporary file is left and the exception
/// propagates; the target is then untouched. Creates a missing directory (and, for a
/// target whose directory may be a link, its missing parents).
void write_file_atomically(const WriteTarget& target, const std::function<void(std::ostream&)>& write);

void write_text_atomically(const WriteTarget& target, std::string_view text);

/// Creates `path` with `bytes`, exclusively and never through a link (O_CREAT | O_EXCL |
/// O_NOFOLLOW): false when a file or link already has the name. Throws on any other failure,
/// leaving no file behind.
bool create_file_exclusively(const std::filesystem::path& path, std::string_view bytes);

}  // namespace eyeray::io
