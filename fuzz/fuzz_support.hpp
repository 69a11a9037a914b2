// What the fuzz targets (fuzz/fuzz_*.cpp, docs/fuzzing.md) share: the process's scratch
// directory, into which each input is written as a file (every reader under test reads files),
// the small valid files that inputs may name, and the way a target reports a finding.
//
// A target's entry function takes one input and hands it to the reader under test, catching
// the exceptions that the reader documents for bad input. Anything else is a finding: an
// exception of another type leaves the entry function (std::terminate: abort), a crash, a
// sanitizer report, a hang (libFuzzer's -timeout) or a leak.
#pragma once

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <stdexcept>
#include <typeinfo>

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define EYERAY_FUZZ_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define EYERAY_FUZZ_ASAN 1
#endif
#ifdef EYERAY_FUZZ_ASAN
#include <sanitizer/asan_interface.h>
#include <sanitizer/common_interface_defs.h>
#endif

namespace eyeray::fuzz {

/// This process's scratch directory: made on first use under the system temp directory
/// ($TMPDIR), removed when the process exits normally.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    std::string pattern = (std::filesystem::temp_directory_path() / "eyeray-fuzz-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      std::perror("eyeray fuzz: cannot make a scratch directory");
      std::abort();
    }
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(scratch(), ignored);
    });
    return std::filesystem::path(pattern);
  }();
  return dir;
}

/// Writes `bytes` to the file `name` of the scratch directory (replacing it); its path.
inline std::filesystem::path put_file(const std::string& name, std::string_view bytes) {
  const std::filesystem::path path = scratch() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    std::fprintf(stderr, "eyeray fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A finding the sanitizers cannot see (a reader broke its contract): said, then abort().
[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "eyeray fuzz: FINDING: %s\n", what.c_str());
  std::abort();
}

/// A refusal (expected): shown with EYERAY_FUZZ_VERBOSE=1 set, to see why a seed is refused.
inline void note_refusal(const std::exception& e) {
  static const bool verbose = std::getenv("EYERAY_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "refused: %s\n", e.what());
}

/// A refusal must be of the documented type itself: a type derived from it comes from a path
/// the reader did not foresee (std::filesystem::filesystem_error, std::range_error, ...).
template <class Documented>
void check_refusal(const Documented& e, const char* reader) {
  note_refusal(e);
  if (typeid(e) != typeid(Documented))
    finding(std::string(reader) + " threw " + typeid(e).name() + ", not the documented " + typeid(Documented).name() +
            ": " + e.what());
}

// ---- the mesh importer's child process ------------------------------------------------------
//
// io::read_mesh_file runs assimp in a forked child and turns the child's crash, abort, hang or
// exhausted memory into a refusal, by design. So in the child (pthread_atfork) the crash
// handlers of libFuzzer and the sanitizers are put back to the default, lest they take the
// child's designed crash for a finding (and write an artifact); but a sanitizer's report of a
// memory error in the child (in eyeray's own code, which is instrumented) is still a finding:
// the child leaves a mark, which the parent turns into an abort (check_importer_child).

namespace detail {
inline char child_mark[4096];  // the mark's path, set before any fork

#ifdef EYERAY_FUZZ_ASAN
/// In the child, when a sanitizer is about to end it: running out of memory is the reader's
/// designed refusal (the importer's exit 3); any other report leaves the mark.
inline void child_dies() {
  const char* kind = __asan_get_report_description();
  for (const char* oom : {"out-of-memory", "allocation-size-too-big", "calloc-overflow", "rss-limit-exceeded"})
    if (kind != nullptr && std::strcmp(kind, oom) == 0) ::_exit(3);
  const int fd = ::open(child_mark, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd >= 0) ::close(fd);
}
#endif

inline void in_child() {
  for (const int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL, SIGTRAP, SIGALRM, SIGXCPU}) ::signal(sig, SIG_DFL);
#ifdef EYERAY_FUZZ_ASAN
  __sanitizer_set_death_callback(child_dies);
#endif
}
}  // namespace detail

/// Once, before the first input: the importer's children as above.
inline void contain_importer_child() {
  const std::string mark = (scratch() / "child-sanitizer-report").string();
  std::snprintf(detail::child_mark, sizeof detail::child_mark, "%s", mark.c_str());
  ::pthread_atfork(nullptr, nullptr, detail::in_child);
}

/// After each input: a finding if a child reported.
inline void check_importer_child() {
  if (detail::child_mark[0] != '\0' && ::access(detail::child_mark, F_OK) == 0)
    finding("a sanitizer reported in the mesh importer's child process (its report is above)");
}

// ---- files that inputs may name (each target writes those it needs at its start) ----------

/// A 2 x 1 mm plate of two triangles (OBJ), as a scene's head_mesh.file "mesh.obj".
inline constexpr std::string_view plate_obj =
    "v -3 -3.3 0\nv 3 -3.3 0\nv 3 -0.3 0\nv -3 -0.3 0\nf 1 2 3\nf 1 3 4\n";

/// The smallest valid scene, as a dataset's or sequence's base scene "scene.json".
inline constexpr std::string_view minimal_scene = R"({"camera": {"position_mm": [0.0, 0.0, 50.0]}})";

/// A small scene with lids, a face, LEDs and a sensor, as a base scene "face.json".
inline constexpr std::string_view face_scene = R"({
  "camera": {"position_mm": [8.0, -24.0, 36.0], "look_at_mm": [0.0, 0.0, 10.0], "resolution_px": [64, 48],
             "focal_length_mm": 2.8, "pixel_pitch_um": 30.0, "f_number": 4.0},
  "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [40.0, 20.0, 1000.0]}},
  "leds": [{"position_mm": [-14.0, 10.0, 36.0]}, {"position_mm": [16.0, 8.0, 36.0]}],
  "eyelids": {"closedness": 0.15},
  "face": {},
  "sensor": {"preset": "machine_vision_nir"}
})";

/// The base scenes that a dataset or sequence spec may name: "scene.json" and "face.json".
inline void put_base_scenes() {
  put_file("scene.json", minimal_scene);
  put_file("face.json", face_scene);
}

}  // namespace eyeray::fuzz
