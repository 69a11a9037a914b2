// Atomic file writes: the content is made in memory, written to a temporary in the target's
// directory that is created exclusively and never through a symbolic link (O_CREAT | O_EXCL |
// O_NOFOLLOW: a link planted under a guessed temporary name in a shared directory is never
// followed, so no other file is truncated), then renamed over the target (rename(2) replaces
// a link at the target's name, it does not write through it).
#include "eyeray/io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

namespace eyeray::io {
namespace {
/// Unique among processes and threads (pid, thread and a per-process counter) and not to be
/// guessed (64 random bits), so that nobody can plant a file under the name beforehand.
std::string temporary_suffix() {
  static std::atomic<unsigned long> counter{0};
  std::random_device entropy;
  const std::uint64_t random = (std::uint64_t{entropy()} << 32) ^ entropy();
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(random));
  return std::to_string(::getpid()) + "." +
         std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id()) % 1000000) + "." +
         std::to_string(counter++) + "." + hex;
}
}  // namespace

bool create_file_exclusively(const std::filesystem::path& path, std::string_view bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno == EEXIST) return false;
    throw std::runtime_error(path.string() + ": cannot create the file (" + std::strerror(errno) + ")");
  }
  bool written = true;
  for (std::size_t done = 0; done < bytes.size() && written;) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    written = n > 0;
    if (written) done += static_cast<std::size_t>(n);
  }
  written = ::close(fd) == 0 && written;
  if (!written) {
    ::unlink(path.c_str());
    throw std::runtime_error(path.string() + ": write failed");
  }
  return true;
}

void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  std::ostringstream content;
  write(content);
  if (!content) throw std::runtime_error(path.string() + ": the content could not be made");
  const std::string bytes = std::move(content).str();
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  fs::create_directories(parent);
  // A fresh name until one can be created exclusively (a planted file or link takes none).
  fs::path temporary;
  bool created = false;
  for (int attempt = 0; attempt < 16 && !created; ++attempt) {
    std::string name = ".";
    name.append(path.filename().string()).append(".tmp.").append(temporary_suffix()).append(path.extension().string());
    temporary = parent / name;
    created = create_file_exclusively(temporary, bytes);
  }
  if (!created) throw std::runtime_error(temporary.string() + ": cannot create the file (taken)");
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec) {
    ::unlink(temporary.c_str());
    throw std::runtime_error(path.string() + ": write failed (" + ec.message() + ")");
  }
}

void write_text_atomically(const std::filesystem::path& path, std::string_view text) {
  write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

}  // namespace eyeray::io
