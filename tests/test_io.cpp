// Tests of the image writers: PNG round trips through libpng's reader, exact 8- and 16-bit
// values, and refusal of inconsistent input without leaving a file behind.
#include <gtest/gtest.h>
#include <png.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "eyeray/io/atomic_file.hpp"
#include "eyeray/io/png.hpp"

namespace {

namespace fs = std::filesystem;

TEST(Png, SixteenAndEightBitValuesRoundTripExactly) {
  const fs::path dir = fs::temp_directory_path() / "eyeray_test_png";
  fs::remove_all(dir);
  const int w = 37, h = 11;  // odd sizes: no row padding assumptions
  for (const int bits : {8, 16}) {
    std::vector<std::uint16_t> pixels(w * h);
    const int max_value = (1 << bits) - 1;
    for (int i = 0; i < w * h; ++i) pixels[i] = static_cast<std::uint16_t>((i * 7919) % (max_value + 1));
    pixels[0] = 0;
    pixels[1] = static_cast<std::uint16_t>(max_value);
    const fs::path file = dir / ("image" + std::to_string(bits) + ".png");
    eyeray::io::write_png_gray(file, w, h, bits, pixels);
    const auto back = eyeray::io::read_png_gray(file);
    EXPECT_EQ(back.width, w);
    EXPECT_EQ(back.height, h);
    EXPECT_EQ(back.bits, bits);
    EXPECT_EQ(back.pixels, pixels);
  }
  // Only the two images: no temporary files left.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 2);
  fs::remove_all(dir);
}

TEST(Png, NoColourSpaceChunksAreWritten) {
  // Independent of libpng's reader: scan the chunk types in the file itself.
  const fs::path file = fs::temp_directory_path() / "eyeray_test_png_chunks.png";
  for (const int bits : {8, 16}) {
    std::vector<std::uint16_t> pixels(12, 3);
    eyeray::io::write_png_gray(file, 4, 3, bits, pixels);
    std::ifstream in(file, std::ios::binary);
    std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 8u);
    std::vector<std::string> chunks;
    for (std::size_t at = 8; at + 8 <= bytes.size();) {
      const std::size_t length = (std::size_t(bytes[at]) << 24) | (bytes[at + 1] << 16) | (bytes[at + 2] << 8) | bytes[at + 3];
      chunks.emplace_back(bytes.begin() + at + 4, bytes.begin() + at + 8);
      at += 12 + length;
    }
    ASSERT_FALSE(chunks.empty());
    EXPECT_EQ(chunks.front(), "IHDR");
    EXPECT_EQ(bytes[8 + 8 + 8], bits);  // the bit depth byte of IHDR
    for (const auto& c : chunks) EXPECT_TRUE(c == "IHDR" || c == "IDAT" || c == "IEND") << c;
  }
  fs::remove(file);
}

TEST(Png, InconsistentInputIsRefusedAndWritesNothing) {
  const fs::path file = fs::temp_directory_path() / "eyeray_test_png_bad.png";
  fs::remove(file);
  std::vector<std::uint16_t> pixels(10);
  EXPECT_THROW(eyeray::io::write_png_gray(file, 4, 4, 8, pixels), std::invalid_argument);
  EXPECT_THROW(eyeray::io::write_png_gray(file, 5, 2, 12, pixels), std::invalid_argument);
  pixels[3] = 256;  // beyond 8 bits: refused, not clamped
  EXPECT_THROW(eyeray::io::write_png_gray(file, 5, 2, 8, pixels), std::invalid_argument);
  EXPECT_FALSE(fs::exists(file));
}

}  // namespace

#include "eyeray/io/exr.hpp"

namespace {

// An interlaced (Adam7) 16-bit PNG, written here with libpng directly, reads back exactly
// (user iris images may be interlaced).
TEST(Png, InterlacedFilesAreRead) {
  const auto path = std::filesystem::temp_directory_path() / ("eyeray_interlaced_" + std::to_string(::getpid()) + ".png");
  const int w = 13, h = 11;
  std::vector<std::uint16_t> values(w * h);
  for (int i = 0; i < w * h; ++i) values[i] = static_cast<std::uint16_t>((i * 2654435761u) >> 16);
  {
    FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    png_init_io(png, f);
    png_set_IHDR(png, info, w, h, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_ADAM7, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    std::vector<std::uint8_t> bytes(2 * w * h);
    for (int i = 0; i < w * h; ++i) {
      bytes[2 * i] = static_cast<std::uint8_t>(values[i] >> 8);
      bytes[2 * i + 1] = static_cast<std::uint8_t>(values[i] & 0xff);
    }
    std::vector<png_bytep> rows(h);
    for (int y = 0; y < h; ++y) rows[y] = bytes.data() + 2 * w * y;
    png_write_image(png, rows.data());
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
  }
  const auto img = eyeray::io::read_png_gray(path);
  std::filesystem::remove(path);
  ASSERT_EQ(img.width, w);
  ASSERT_EQ(img.height, h);
  EXPECT_EQ(img.bits, 16);
  EXPECT_EQ(img.pixels, values);
}

// ---- the PNG reader on hostile input (issue 14) ----------------------------------------

std::vector<std::uint8_t> file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void put_bytes(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                              static_cast<std::streamsize>(bytes.size()));
}
/// Whether reading `path` is refused with a message that names the file and contains `what`.
::testing::AssertionResult refused(const fs::path& path, const std::string& what,
                                   const eyeray::io::PngReadLimits& limits = {}) {
  try {
    eyeray::io::read_png_gray(path, limits);
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    if (m.find(path.string()) != std::string::npos && m.find(what) != std::string::npos)
      return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "refused, but with: " << m;
  }
  return ::testing::AssertionFailure() << "accepted";
}

/// A temporary directory for one test.
struct PngDir {
  fs::path path = fs::temp_directory_path() / ("eyeray_png_hostile_" + std::to_string(::getpid()));
  PngDir() { fs::remove_all(path); fs::create_directories(path); }
  ~PngDir() { fs::remove_all(path); }
};

/// A small 16-bit noise image written by eyeray's writer.
fs::path noise_png(const fs::path& dir, int w, int h) {
  std::vector<std::uint16_t> v(static_cast<std::size_t>(w) * h);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<std::uint16_t>((i * 2654435761u) >> 13);
  const fs::path p = dir / "noise.png";
  eyeray::io::write_png_gray(p, w, h, 16, v);
  return p;
}

// A decompression bomb: a small file whose header claims a huge image is refused from the
// header, before anything is decoded. The IHDR's size is patched (with its CRC recomputed by
// zlib's crc32, independent of the reader) to beyond the side limit and beyond the pixel
// limit.
TEST(Png, HugeImagesAreRefusedFromTheHeader) {
  PngDir dir;
  const auto original = file_bytes(noise_png(dir.path, 4, 4));
  ASSERT_GT(original.size(), 33u);
  auto with_size = [&](std::uint32_t w, std::uint32_t h) {
    auto b = original;
    // Signature (8), IHDR length (4), "IHDR" (4), width (4), height (4), ...; CRC over type+data.
    for (int k = 0; k < 4; ++k) {
      b[16 + k] = static_cast<std::uint8_t>(w >> (24 - 8 * k));
      b[20 + k] = static_cast<std::uint8_t>(h >> (24 - 8 * k));
    }
    const std::uint32_t crc = static_cast<std::uint32_t>(crc32(0, b.data() + 12, 17));
    for (int k = 0; k < 4; ++k) b[29 + k] = static_cast<std::uint8_t>(crc >> (24 - 8 * k));
    const fs::path p = dir.path / ("claims_" + std::to_string(w) + "x" + std::to_string(h) + ".png");
    put_bytes(p, b);
    return p;
  };
  EXPECT_TRUE(refused(with_size(16384 * 2, 16384 * 2), "not a readable PNG"));
  EXPECT_TRUE(refused(with_size(16385, 4), "not a readable PNG"));
  EXPECT_TRUE(refused(with_size(9000, 9000), "9000 x 9000 pixels: more than the 67108864 pixels"));
  // The limits are the caller's: the same 4 x 4 file is refused below 16 pixels, read at 16.
  const fs::path small = noise_png(dir.path, 4, 4);
  eyeray::io::PngReadLimits limits;
  limits.max_pixels = 15;
  EXPECT_TRUE(refused(small, "4 x 4 pixels: more than the 15 pixels", limits));
  limits.max_pixels = 16;
  EXPECT_EQ(eyeray::io::read_png_gray(small, limits).pixels.size(), 16u);
  limits.max_file_bytes = 10;
  EXPECT_TRUE(refused(small, "more than the 10 bytes allowed", limits));
}

// Every truncation of a valid file is refused (never read as if complete, never a crash), and
// so is a file with a corrupted byte anywhere past the signature (CRC or zlib check) unless
// the byte lies where libpng does not look; none may crash.
TEST(Png, TruncatedAndCorruptFilesAreRefused) {
  PngDir dir;
  const auto original = file_bytes(noise_png(dir.path, 23, 17));
  const fs::path p = dir.path / "cut.png";
  for (std::size_t n = 0; n < original.size(); ++n) {
    put_bytes(p, std::vector<std::uint8_t>(original.begin(), original.begin() + static_cast<std::ptrdiff_t>(n)));
    EXPECT_THROW(eyeray::io::read_png_gray(p), std::runtime_error) << "cut at " << n << " of " << original.size();
  }
  int refusals = 0;
  for (std::size_t n = 8; n < original.size(); ++n) {
    auto b = original;
    b[n] ^= 0x5a;
    put_bytes(p, b);
    try {
      eyeray::io::read_png_gray(p);
    } catch (const std::runtime_error&) {
      ++refusals;
    }
  }
  // Every chunk is CRC-checked by default: each corrupted byte is caught.
  EXPECT_EQ(refusals, static_cast<int>(original.size() - 8));
}

// A chunk that claims more bytes than the file holds is refused before libpng allocates its
// claim: a 133-byte file whose tEXt chunk claimed 2 GB had 2 GB allocated and touched
// (found by fuzz_png: fuzz/regressions/png/text-chunk-claims-2GB.png).
TEST(Png, ChunksLongerThanTheFileAreRefusedBeforeTheyAreAllocated) {
  PngDir dir;
  auto b = file_bytes(noise_png(dir.path, 4, 4));
  // After the signature and IHDR (8 + 25 bytes): a tEXt chunk's header claiming 0x7965000e bytes.
  const std::vector<std::uint8_t> text = {0x79, 0x65, 0x00, 0x0e, 't', 'E', 'X', 't', 'C', 'o', 'm'};
  b.insert(b.begin() + 33, text.begin(), text.end());
  const fs::path p = dir.path / "claims_2GB_text.png";
  put_bytes(p, b);
  rusage before{}, after{};
  ::getrusage(RUSAGE_SELF, &before);
  EXPECT_TRUE(refused(p, "truncated: the chunk at byte 33 claims 2036662286 bytes, more than the file holds"));
  ::getrusage(RUSAGE_SELF, &after);
  EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 256 * 1024) << "kB more at the peak";
}

// Only regular files are read: a FIFO (which would block a plain open until a writer comes)
// and a directory are refused at once.
TEST(Png, OnlyRegularFilesAreRead) {
  PngDir dir;
  const fs::path fifo = dir.path / "fifo.png";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_TRUE(refused(fifo, "not a regular file"));
  EXPECT_TRUE(refused(dir.path, "not a regular file"));
  EXPECT_TRUE(refused(dir.path / "missing.png", "cannot open"));
}

// A file in a directory of eyeray's own (a dataset's images/) is never written through a link
// planted in that directory's place; a directory the user names may be a link, as before.
TEST(AtomicWrite, OwnDirectoriesAreNeverReachedThroughALink) {
  PngDir dir;
  fs::create_directories(dir.path / "victim");
  fs::create_directories(dir.path / "out" / "images");
  fs::create_directory_symlink(dir.path / "victim", dir.path / "out" / "linked");
  const std::vector<std::uint16_t> pixels(4, 7);
  // Into a real subdirectory, and one made on the way: written.
  eyeray::io::write_png_gray(eyeray::io::WriteTarget::in_own_directory(dir.path / "out" / "images" / "a.png"), 2, 2, 8,
                             pixels);
  eyeray::io::write_text_atomically(eyeray::io::WriteTarget::in_own_directory(dir.path / "out" / "records" / "a.json"),
                                    "{}");
  EXPECT_TRUE(fs::is_regular_file(dir.path / "out" / "images" / "a.png"));
  EXPECT_TRUE(fs::is_regular_file(dir.path / "out" / "records" / "a.json"));
  // Through the planted link: refused, nothing in the victim's folder.
  try {
    eyeray::io::write_png_gray(eyeray::io::WriteTarget::in_own_directory(dir.path / "out" / "linked" / "a.png"), 2, 2,
                               8, pixels);
    ADD_FAILURE() << "written through a link";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("linked: not a directory of its own"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_empty(dir.path / "victim"));
  // A file planted as the directory: refused too.
  std::ofstream(dir.path / "out" / "plain") << "x";
  EXPECT_THROW(eyeray::io::write_text_atomically(eyeray::io::WriteTarget::in_own_directory(dir.path / "out" / "plain" / "a"),
                                                 "{}"),
               std::runtime_error);
  // A user's output directory that is a link is followed, as the user meant.
  fs::create_directory_symlink(dir.path / "victim", dir.path / "my-out");
  eyeray::io::write_text_atomically(dir.path / "my-out" / "truth.json", "{}");
  EXPECT_TRUE(fs::is_regular_file(dir.path / "victim" / "truth.json"));
  // No temporaries anywhere.
  for (const auto& e : fs::recursive_directory_iterator(dir.path))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
}

TEST(Exr, FloatPlanesRoundTripExactlyAndAtomically) {
  const fs::path dir = fs::temp_directory_path() / "eyeray_test_exr";
  fs::remove_all(dir);
  const int w = 23, h = 9;
  std::vector<float> radiance(w * h), coverage(w * h);
  for (int i = 0; i < w * h; ++i) {
    radiance[i] = 1e-6f * static_cast<float>(i * i) + 0.125f;  // not representable in half
    coverage[i] = static_cast<float>(i % 7) / 7.0f;
  }
  const fs::path file = dir / "image.exr";
  eyeray::io::write_exr(file, w, h, {{"Y", radiance}, {"coverage.pupil", coverage}});
  const auto back = eyeray::io::read_exr(file);
  EXPECT_EQ(back.width, w);
  EXPECT_EQ(back.height, h);
  ASSERT_EQ(back.planes.size(), 2u);
  for (const auto& [name, values] : back.planes) {
    if (name == "Y") EXPECT_EQ(values, radiance);
    else if (name == "coverage.pupil") EXPECT_EQ(values, coverage);
    else ADD_FAILURE() << "unexpected channel " << name;
  }
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);  // no temporary left
  std::vector<float> wrong(5);
  EXPECT_THROW(eyeray::io::write_exr(dir / "bad.exr", w, h, {{"Y", wrong}}), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir / "bad.exr"));
  fs::remove_all(dir);
}

// ---- the EXR reader on hostile input (issue 14) ------------------------------------------

// Every truncation of a valid file is refused naming the file, and a header whose data window
// claims a huge image (patched here in the file's bytes) is refused before decoding.
TEST(Exr, TruncatedFilesAndHugeWindowsAreRefused) {
  PngDir dir;
  const fs::path good = dir.path / "good.exr";
  std::vector<float> y(6 * 5), z(6 * 5);
  for (std::size_t i = 0; i < y.size(); ++i) {
    y[i] = static_cast<float>(i) * 0.25f;
    z[i] = -static_cast<float>(i);
  }
  eyeray::io::write_exr(good, 6, 5, {{"Y", y}, {"Z", z}});
  const auto original = file_bytes(good);
  ASSERT_EQ(eyeray::io::read_exr(good).planes.size(), 2u);
  const fs::path cut = dir.path / "cut.exr";
  for (std::size_t n = 0; n < original.size(); ++n) {
    put_bytes(cut, std::vector<std::uint8_t>(original.begin(), original.begin() + static_cast<std::ptrdiff_t>(n)));
    try {
      eyeray::io::read_exr(cut);
      ADD_FAILURE() << "a file cut at " << n << " of " << original.size() << " bytes was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(cut.string()), std::string::npos) << e.what();
    }
  }
  // The dataWindow attribute: name, type "box2i", size 16, then xMin yMin xMax yMax (int32 LE).
  const std::string key = std::string("dataWindow") + '\0' + "box2i" + '\0';
  const auto at = std::search(original.begin(), original.end(), key.begin(), key.end());
  ASSERT_NE(at, original.end());
  const std::size_t values = static_cast<std::size_t>(at - original.begin()) + key.size() + 4;
  // A window of side x side pixels, refused before any table of its size is made: beyond
  // 16384 a side by OpenEXR's own header check (set to eyeray's limit), beyond 2^26 pixels
  // by eyeray's.
  auto refusal_of_window = [&](std::int32_t side) -> std::string {
    auto patched = original;
    const std::int32_t last = side - 1;
    std::memcpy(patched.data() + values + 8, &last, 4);
    std::memcpy(patched.data() + values + 12, &last, 4);
    // Room for the line-offset table that OpenEXR reads with the header (zeros: no valid offset).
    patched.resize(patched.size() + (1u << 16), 0);
    const fs::path bomb = dir.path / "bomb.exr";
    put_bytes(bomb, patched);
    try {
      eyeray::io::read_exr(bomb);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "accepted";
  };
  const std::string too_wide = refusal_of_window(20000);
  EXPECT_NE(too_wide.find("The width of the data window exceeds the maximum width of 16384"), std::string::npos)
      << too_wide;
  const std::string too_many = refusal_of_window(9000);
  EXPECT_NE(too_many.find("9000 x 9000 pixels: outside 1 .. 16384 a side and 67108864 pixels"), std::string::npos)
      << too_many;
  // And only regular files.
  ASSERT_EQ(::mkfifo((dir.path / "fifo.exr").c_str(), 0600), 0);
  EXPECT_THROW(eyeray::io::read_exr(dir.path / "fifo.exr"), std::runtime_error);
}

// An attribute that claims more bytes than the file holds is refused before OpenEXR allocates
// its claim: a 336-byte file with an attribute of an unknown type claiming 1.9 GB had 1.9 GB
// allocated (found by fuzz_exr: fuzz/regressions/exr/attribute-claims-1.9GB.exr). Here an
// opaque attribute claiming 0x70000000 bytes, first in the header of a valid file.
TEST(Exr, AttributesLongerThanTheFileAreRefusedBeforeTheyAreAllocated) {
  PngDir dir;
  const fs::path good = dir.path / "good.exr";
  std::vector<float> y(4 * 3, 0.5f);
  eyeray::io::write_exr(good, 4, 3, {{"Y", y}});
  auto b = file_bytes(good);
  const std::string attribute = std::string("junk") + '\0' + "opaque" + '\0' + std::string("\0\0\0\x70", 4);
  b.insert(b.begin() + 8, attribute.begin(), attribute.end());
  const fs::path p = dir.path / "claims.exr";
  put_bytes(p, b);
  try {
    eyeray::io::read_exr(p);
    ADD_FAILURE() << "read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(p.string() + ": not a readable EXR (truncated: the header's attribute at byte 8 "
                                         "claims 1879048192 bytes, more than the file holds)"),
              std::string::npos)
        << e.what();
  }
  // The same attribute with its size true (4 bytes of value) is read past, as OpenEXR does.
  // The file's one data chunk (3 lines, ZIP's 16 a chunk) follows the offset table that ends
  // the header: its entry, the chunk's position, moves with the inserted bytes.
  auto fine = file_bytes(good);
  std::size_t table = 8;
  for (std::uint64_t v = 0; table + 8 <= fine.size(); ++table) {
    std::memcpy(&v, fine.data() + table, 8);
    if (v == table + 8) break;
  }
  ASSERT_LT(table + 8, fine.size());
  const std::string small = std::string("junk") + '\0' + "opaque" + '\0' + std::string("\x04\0\0\0abcd", 8);
  const std::uint64_t moved = table + 8 + small.size();
  std::memcpy(fine.data() + table, &moved, 8);
  fine.insert(fine.begin() + 8, small.begin(), small.end());
  put_bytes(p, fine);
  EXPECT_EQ(eyeray::io::read_exr(p).planes.size(), 1u);
}

}  // namespace
