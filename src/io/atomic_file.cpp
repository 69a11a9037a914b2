// Atomic file writes: the content is made in memory, written to a temporary in the target's
// directory that is created exclusively and never through a symbolic link (O_CREAT | O_EXCL |
// O_NOFOLLOW: a link planted under a guessed temporary name in a shared directory is never
// followed, so no other file is truncated), then renamed over the target (rename(2) replaces
// a link at the target's name, it does not write through it).
#include "eyeray/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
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


/// Creates `name` in the directory `dir_fd` with `bytes`, exclusively and never through a
/// link: false when the name is taken; throws (leaving no file) on any other failure.
/// `shown` names the file in messages.
bool create_exclusively_at(int dir_fd, const std::string& name, std::string_view bytes, const std::string& shown) {
  const int fd = ::openat(dir_fd, name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno == EEXIST) return false;
    throw std::runtime_error(shown + ": cannot create the file (" + std::strerror(errno) + ")");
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
    ::unlinkat(dir_fd, name.c_str(), 0);
    throw std::runtime_error(shown + ": write failed");
  }
  return true;
}

/// A directory held open (O_DIRECTORY, and O_NOFOLLOW when it may not be a link).
class OpenDirectory {
 public:
  OpenDirectory(const std::filesystem::path& dir, bool may_be_link)
      : fd_(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC | (may_be_link ? 0 : O_NOFOLLOW))) {
    if (fd_ < 0) {
      const bool link = errno == ELOOP || (errno == ENOTDIR && !may_be_link);
      throw std::runtime_error(dir.string() + (link ? ": not a directory of its own (a symbolic link or a file)"
                                                    : ": cannot open the directory (" + std::string(std::strerror(errno)) + ")"));
    }
  }
  ~OpenDirectory() { ::close(fd_); }
  OpenDirectory(const OpenDirectory&) = delete;
  OpenDirectory& operator=(const OpenDirectory&) = delete;
  int fd() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

bool create_file_exclusively(const std::filesystem::path& path, std::string_view bytes) {
  return create_exclusively_at(AT_FDCWD, path.string(), bytes, path.string());
}

void write_file_atomically(const WriteTarget& target, const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  const fs::path& path = target.path();
  std::ostringstream content;
  write(content);
  if (!content) throw std::runtime_error(path.string() + ": the content could not be made");
  const std::string bytes = std::move(content).str();
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (target.directory_may_be_link()) {
    fs::create_directories(parent);
  } else if (::mkdir(parent.c_str(), 0777) != 0 && errno != EEXIST) {  // the umask decides
    throw std::runtime_error(parent.string() + ": cannot create the directory (" + std::strerror(errno) + ")");
  }
  const OpenDirectory dir(parent, target.directory_may_be_link());
  const std::string final_name = path.filename().string();
  // A fresh name until one can be created exclusively (a planted file or link takes none).
  std::string temporary;
  bool created = false;
  for (int attempt = 0; attempt < 16 && !created; ++attempt) {
    temporary = "." + final_name + ".tmp." + temporary_suffix() + path.extension().string();
    created = create_exclusively_at(dir.fd(), temporary, bytes, (parent / temporary).string());
  }
  if (!created) throw std::runtime_error((parent / temporary).string() + ": cannot create the file (taken)");
  if (::renameat(dir.fd(), temporary.c_str(), dir.fd(), final_name.c_str()) != 0) {
    const int error = errno;
    ::unlinkat(dir.fd(), temporary.c_str(), 0);
    throw std::runtime_error(path.string() + ": write failed (" + std::strerror(error) + ")");
  }
}

void write_text_atomically(const WriteTarget& target, std::string_view text) {
  write_file_atomically(target, [&](std::ostream& out) { out << text; });
}

}  // namespace eyeray::io
