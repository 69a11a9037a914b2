// Head meshes through assimp (see mesh_file.hpp), read as untrusted input. assimp crashes or
// aborts on some malformed files (face indices past the vertex list, truncated bodies: issue
// 14), and no check before it can foresee every such path. So the importer runs in a child
// process (fork) that sends back plain arrays through a pipe; the parent checks every count,
// index and number it receives, and a child that crashes, aborts, hangs (a time limit) or runs
// out of memory (an address-space limit) becomes a refusal naming the file, never the end of
// the caller. In the child, assimp sees the file system through an IOSystem confined to the
// mesh's folder: a reference (a glTF buffer or image, an OBJ material library) that climbs
// out of it, or is not a regular file, does not open.
#include "eyeray/io/mesh_file.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <assimp/DefaultIOSystem.h>
#include <assimp/Importer.hpp>
#include <cerrno>
#include <array>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace eyeray::io {
namespace {

namespace fs = std::filesystem;

/// Whether `path` names a regular file (links followed) inside `folder` (both made canonical,
/// so "..", links and repeated separators cannot climb out).
bool regular_file_inside(const fs::path& path, const fs::path& folder) {
  std::error_code ec;
  const fs::path canonical = fs::canonical(path, ec);
  if (ec || !fs::is_regular_file(canonical, ec) || ec) return false;
  const auto rel = canonical.lexically_relative(folder);
  return !rel.empty() && *rel.begin() != "..";
}

/// assimp's file system, confined: only the mesh file itself and regular files inside one
/// folder exist and open.
class ConfinedIOSystem : public Assimp::DefaultIOSystem {
 public:
  ConfinedIOSystem(fs::path mesh_file, fs::path folder, bool confine)
      : mesh_file_(std::move(mesh_file)), folder_(std::move(folder)), confine_(confine) {}
  bool Exists(const char* file) const override { return allowed(file) && DefaultIOSystem::Exists(file); }
  Assimp::IOStream* Open(const char* file, const char* mode = "rb") override {
    if (!allowed(file) || std::strchr(mode, 'w') || std::strchr(mode, 'a')) return nullptr;
    return DefaultIOSystem::Open(file, mode);
  }

 private:
  bool allowed(const char* file) const {
    std::error_code ec;
    if (!confine_) return fs::is_regular_file(file, ec);
    if (fs::canonical(file, ec) == mesh_file_ && !ec) return true;
    return regular_file_inside(file, folder_);
  }
  fs::path mesh_file_;  ///< canonical
  fs::path folder_;     ///< canonical
  bool confine_;
};

// ---- the wire between child and parent: counts, then the arrays, native byte order --------

void put(std::vector<char>& out, const void* data, std::size_t bytes) {
  const char* p = static_cast<const char*>(data);
  out.insert(out.end(), p, p + bytes);
}

/// In the child: import, flatten to positions (3 doubles), normals (3 doubles) and triangles
/// (3 uint32 into the positions), and the error text if any. Layout: status (u8: 0 ok, 1
/// error), then for ok: vertex count (u64), triangle count (u64), positions, normals,
/// triangles; for error: the message's length (u64) and its bytes.
std::vector<char> import_in_child(const fs::path& path, const MeshReadOptions& options) {
  std::vector<char> out;
  Assimp::Importer importer;
  // The folder as named (assimp resolves references against the path it is given, so a mesh
  // named through a link refers to files beside the link, not beside its target).
  importer.SetIOHandler(new ConfinedIOSystem(fs::canonical(path), fs::canonical(fs::absolute(path).parent_path()),
                                             options.confine_references));
  // Points and lines are dropped; everything else becomes triangles in one frame. The data
  // structure is validated before any other step (indices within the vertex list, counts).
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      path.string(), aiProcess_ValidateDataStructure | aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_PreTransformVertices | aiProcess_GenSmoothNormals | aiProcess_SortByPType |
                         aiProcess_FindDegenerates);
  if (scene == nullptr) {
    const std::string message = importer.GetErrorString();
    const std::uint8_t status = 1;
    const std::uint64_t length = message.size();
    put(out, &status, 1);
    put(out, &length, sizeof length);
    put(out, message.data(), message.size());
    return out;
  }
  std::vector<double> positions, normals;
  std::vector<std::uint32_t> triangles;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    const std::uint64_t base = positions.size() / 3;
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      positions.insert(positions.end(), {p.x, p.y, p.z});
      const aiVector3D n = mesh->mNormals ? mesh->mNormals[v] : aiVector3D(0, 0, 0);
      normals.insert(normals.end(), {n.x, n.y, n.z});
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k) triangles.push_back(static_cast<std::uint32_t>(base + face.mIndices[k]));
    }
  }
  const std::uint8_t status = 0;
  const std::uint64_t vertex_count = positions.size() / 3, triangle_count = triangles.size() / 3;
  put(out, &status, 1);
  put(out, &vertex_count, sizeof vertex_count);
  put(out, &triangle_count, sizeof triangle_count);
  put(out, positions.data(), positions.size() * sizeof(double));
  put(out, normals.data(), normals.size() * sizeof(double));
  put(out, triangles.data(), triangles.size() * sizeof(std::uint32_t));
  return out;
}

/// Reads what the child sent; every count is checked against the bytes received.
class Wire {
 public:
  explicit Wire(const std::vector<char>& bytes) : bytes_(bytes) {}
  template <class T>
  bool read(T* out, std::uint64_t count) {
    if (count > (bytes_.size() - at_) / sizeof(T)) return false;
    if (count == 0) return true;  // an empty array's data() may be null: no memcpy from or to it
    std::memcpy(out, bytes_.data() + at_, count * sizeof(T));
    at_ += count * sizeof(T);
    return true;
  }
  bool done() const { return at_ == bytes_.size(); }

 private:
  const std::vector<char>& bytes_;
  std::size_t at_ = 0;
};

/// How the child ended, for the message: its signal or exit code, and the CPU time it used
/// (a SIGKILL is the hard CPU limit only when the time is up; else the kernel's out-of-memory
/// killer or another process sent it).
std::string describe_status(int status, const rusage& usage, int max_seconds) {
  const double cpu_s = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                       1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const std::string name = strsignal(sig);
    if (sig == SIGXCPU || (sig == SIGKILL && cpu_s >= max_seconds))
      return "the importer ran out of time (" + name + " after " + std::to_string(max_seconds) + " s of CPU)";
    if (sig == SIGALRM) return "the importer ran out of time (" + std::to_string(max_seconds + 2) + " s of wall time)";
    if (sig == SIGKILL) return "the importer was killed (" + name + ": out of memory, or by another process)";
    return "the importer crashed on it (" + name + "): the file is malformed";
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 3) return "the importer ran out of memory on it";
  return "the importer failed on it (exit " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")";
}

/// The importer's process and the parent's end of its pipe: on any way out of the parent's
/// code (an exception, bad_alloc included) the pipe is closed and the child killed and
/// reaped, so neither a descriptor nor a zombie is left behind.
class ImporterProcess {
 public:
  ImporterProcess(pid_t pid, int read_fd) : pid_(pid), read_fd_(read_fd) {}
  ImporterProcess(const ImporterProcess&) = delete;
  ImporterProcess& operator=(const ImporterProcess&) = delete;
  ~ImporterProcess() {
    // Killed before its pipe is closed: until then it cannot have exited on a broken pipe,
    // so the pid is still the child's (even where SIGCHLD is ignored and the kernel reaps).
    if (pid_ > 0) ::kill(pid_, SIGKILL);
    close_pipe();
    if (pid_ > 0) wait(nullptr, nullptr);
  }
  int read_fd() const { return read_fd_; }
  void close_pipe() {
    if (read_fd_ >= 0) ::close(read_fd_);
    read_fd_ = -1;
  }
  /// Reaps the child. False when its status cannot be known (ECHILD: the process ignores
  /// SIGCHLD, so the kernel reaped it): the answer's own completeness must then decide.
  bool wait(int* status, rusage* usage) {
    int s = 0;
    rusage u{};
    pid_t r;
    while ((r = ::wait4(pid_, &s, 0, &u)) < 0 && errno == EINTR) {
    }
    pid_ = -1;
    if (r < 0) return false;
    if (status) *status = s;
    if (usage) *usage = u;
    return true;
  }

 private:
  pid_t pid_;
  int read_fd_;
};

}  // namespace

model::TriangleMesh read_mesh_file(const std::filesystem::path& path, const MeshReadOptions& options) {
  // The file itself: a regular file (a FIFO would block the importer) of bounded size.
  {
    std::error_code ec;
    const auto status = fs::status(path, ec);
    if (ec || !fs::exists(status)) throw std::runtime_error("cannot open the file");
    if (!fs::is_regular_file(status)) throw std::runtime_error("not a regular file");
    const auto size = fs::file_size(path, ec);
    if (ec) throw std::runtime_error("cannot read the file's size");
    if (size > options.max_file_bytes)
      throw std::runtime_error(std::to_string(size) + " bytes, more than the " + std::to_string(options.max_file_bytes) +
                               " bytes a mesh file may have");
  }
  int pipe_fds[2];
  if (::pipe2(pipe_fds, O_CLOEXEC) != 0) throw std::runtime_error(std::string("cannot start the importer: ") + std::strerror(errno));
  const pid_t child = ::fork();
  if (child < 0) {
    ::close(pipe_fds[0]);
    ::close(pipe_fds[1]);
    throw std::runtime_error(std::string("cannot start the importer: ") + std::strerror(errno));
  }
  if (child == 0) {
    // The child: limits first, then the import; it leaves by _exit, never returning into the
    // caller's code (no destructors or atexit handlers of the parent's objects run twice).
    ::close(pipe_fds[0]);
    // The limits' signals as the kernel means them, whatever the host program set: default
    // actions, unblocked (a host that ignores SIGALRM would otherwise lose the wall limit).
    for (const int sig : {SIGALRM, SIGXCPU}) ::signal(sig, SIG_DFL);
    sigset_t limits_signals;
    sigemptyset(&limits_signals);
    sigaddset(&limits_signals, SIGALRM);
    sigaddset(&limits_signals, SIGXCPU);
    ::pthread_sigmask(SIG_UNBLOCK, &limits_signals, nullptr);
    const rlimit cpu{static_cast<rlim_t>(options.max_seconds), static_cast<rlim_t>(options.max_seconds) + 1};
    ::setrlimit(RLIMIT_CPU, &cpu);
    // On top of what the child inherits (the parent's threads' stacks and arenas, its scene,
    // and under AddressSanitizer its shadow memory, so the limit holds there too): the
    // address space now, from /proc/self/statm (pages), plus the allowance.
    unsigned long long pages = 0;
    if (FILE* statm = std::fopen("/proc/self/statm", "r")) {
      if (std::fscanf(statm, "%llu", &pages) != 1) pages = 0;
      std::fclose(statm);
    }
    const rlim_t limit = static_cast<rlim_t>(pages * static_cast<unsigned long long>(::sysconf(_SC_PAGESIZE)) +
                                             options.max_memory_bytes);
    const rlimit memory{limit, limit};
    ::setrlimit(RLIMIT_AS, &memory);
    ::alarm(static_cast<unsigned>(options.max_seconds) + 2);  // wall time too (a blocked read)
    int code = 0;
    try {
      const std::vector<char> bytes = import_in_child(path, options);
      std::size_t done = 0;
      while (done < bytes.size()) {
        const ssize_t n = ::write(pipe_fds[1], bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
          code = 4;
          break;
        }
        done += static_cast<std::size_t>(n);
      }
    } catch (const std::bad_alloc&) {
      code = 3;
    } catch (...) {
      code = 5;
    }
    ::close(pipe_fds[1]);
    ::_exit(code);
  }
  ::close(pipe_fds[1]);
  ImporterProcess importer(child, pipe_fds[0]);
  std::vector<char> bytes;
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(importer.read_fd(), buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    if (bytes.size() + static_cast<std::size_t>(n) > options.max_answer_bytes)
      throw std::runtime_error("the mesh is too large: its triangles take more than " +
                               std::to_string(options.max_answer_bytes) + " bytes");
    bytes.insert(bytes.end(), buffer, buffer + n);
  }
  importer.close_pipe();
  int status = 0;
  rusage usage{};
  if (importer.wait(&status, &usage) && !(WIFEXITED(status) && WEXITSTATUS(status) == 0))
    throw std::runtime_error(describe_status(status, usage, options.max_seconds));

  Wire wire(bytes);
  std::uint8_t ok = 255;
  if (!wire.read(&ok, 1)) throw std::runtime_error("the importer sent nothing");
  if (ok == 1) {
    std::uint64_t length = 0;
    if (!wire.read(&length, 1) || length > 4096) throw std::runtime_error("the importer failed");
    std::string message(static_cast<std::size_t>(length), '\0');
    wire.read(message.data(), length);
    throw std::runtime_error(message);
  }
  std::uint64_t vertex_count = 0, triangle_count = 0;
  if (ok != 0 || !wire.read(&vertex_count, 1) || !wire.read(&triangle_count, 1))
    throw std::runtime_error("the importer's answer is malformed");
  std::vector<double> positions, normals;
  std::vector<std::uint32_t> triangles;
  // Sizes bounded by the bytes actually received before anything is allocated.
  if (vertex_count > static_cast<std::uint64_t>(std::numeric_limits<int>::max()) ||
      vertex_count > bytes.size() / (6 * sizeof(double)) || triangle_count > bytes.size() / (3 * sizeof(std::uint32_t)))
    throw std::runtime_error("the importer's answer is malformed");
  positions.resize(3 * vertex_count);
  normals.resize(3 * vertex_count);
  triangles.resize(3 * triangle_count);
  if (!wire.read(positions.data(), positions.size()) || !wire.read(normals.data(), normals.size()) ||
      !wire.read(triangles.data(), triangles.size()) || !wire.done())
    throw std::runtime_error("the importer's answer is malformed");

  model::TriangleMesh out;
  out.positions.reserve(vertex_count);
  out.normals.reserve(vertex_count);
  for (std::uint64_t v = 0; v < vertex_count; ++v) {
    const core::Vec3 p(positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]);
    if (!p.allFinite()) throw std::runtime_error("vertex " + std::to_string(v) + " is not finite");
    out.positions.push_back(p);
    const core::Vec3 n(normals[3 * v], normals[3 * v + 1], normals[3 * v + 2]);
    out.normals.push_back(n.allFinite() && n.norm() > 0.0 ? core::Vec3(n.normalized()) : core::Vec3::UnitZ());
  }
  for (std::uint64_t t = 0; t < triangle_count; ++t) {
    std::array<int, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t index = triangles[3 * t + static_cast<std::uint64_t>(k)];
      if (index >= vertex_count)
        throw std::runtime_error("triangle " + std::to_string(t) + " names vertex " + std::to_string(index) +
                                 " of " + std::to_string(vertex_count));
      tri[static_cast<std::size_t>(k)] = static_cast<int>(index);
    }
    out.triangles.push_back(tri);
  }
  if (out.triangles.empty()) throw std::runtime_error("the file holds no triangle");
  out.parts.assign(out.triangles.size(), model::MeshPart::skin);
  return out;
}

}  // namespace eyeray::io
