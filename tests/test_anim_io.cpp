// Tests of anim_io/ (the exchange-format I/O of the stm tool and pystm): round trips
// of the writers, reading of hand-made PC2/MDD/OBJ files, and a clear error for every
// malformed input.
#include <catch2/catch.hpp>

#include "anim_io.h"
#include "test_support.hpp"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

// Internal to anim_io (aio_internal.h): stm_aio_read_obj and stm_aio_write_obj with
// another size limit than STM_AIO_OBJ_MAX_BYTES.
extern "C" stm_aio_status stm_aio__read_obj_limited(const char *path, uint64_t max_bytes,
                                                    stm_aio_mesh *mesh, char *err,
                                                    size_t err_size);
extern "C" stm_aio_status stm_aio__write_obj_limited(const char *path, uint64_t max_bytes,
                                                     uint32_t num_vertices, const float *xyz,
                                                     size_t num_cells, const uint8_t *cell_types,
                                                     const uint32_t *cell_offsets,
                                                     const uint32_t *connectivity, char *err,
                                                     size_t err_size);

// Internal to anim_io (aio_internal.h): the vectorizable NaN/Inf test of frames to write.
extern "C" int stm_aio__any_non_finite(const float *x, size_t n);

namespace {

// A fresh directory under /tmp, removed (with everything in it) at the end of the test.
class TempDir {
public:
    TempDir()
    {
        char tmpl[] = "/tmp/stm_anim_io_test_XXXXXX";
        const char *d = mkdtemp(tmpl);
        REQUIRE(d != nullptr);
        path_ = d;
    }
    ~TempDir() { remove_tree(path_); }
    TempDir(const TempDir &) = delete;
    TempDir &operator=(const TempDir &) = delete;
    std::string file(const std::string &name) const { return path_ + "/" + name; }
    const std::string &path() const { return path_; }

private:
    static void remove_tree(const std::string &p)
    {
        struct stat sb;
        if (lstat(p.c_str(), &sb) != 0)
            return;
        if (S_ISDIR(sb.st_mode)) {
            if (DIR *d = opendir(p.c_str())) {
                while (struct dirent *de = readdir(d)) {
                    std::string n = de->d_name;
                    if (n != "." && n != "..")
                        remove_tree(p + "/" + n);
                }
                closedir(d);
            }
            rmdir(p.c_str());
        } else {
            unlink(p.c_str());
        }
    }
    std::string path_;
};

bool exists(const std::string &p)
{
    struct stat sb;
    return stat(p.c_str(), &sb) == 0;
}

// Names in a directory other than . and ..
std::vector<std::string> list_dir(const std::string &p)
{
    std::vector<std::string> names;
    if (DIR *d = opendir(p.c_str())) {
        while (struct dirent *de = readdir(d)) {
            std::string n = de->d_name;
            if (n != "." && n != "..")
                names.push_back(n);
        }
        closedir(d);
    }
    return names;
}

void write_bytes(const std::string &path, const std::vector<unsigned char> &bytes)
{
    FILE *fp = std::fopen(path.c_str(), "wb");
    REQUIRE(fp != nullptr);
    if (!bytes.empty())
        REQUIRE(std::fwrite(bytes.data(), 1, bytes.size(), fp) == bytes.size());
    std::fclose(fp);
}

void write_text(const std::string &path, const std::string &text)
{
    write_bytes(path, std::vector<unsigned char>(text.begin(), text.end()));
}

uint32_t float_bits(float f)
{
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

void put_le32(std::vector<unsigned char> &b, uint32_t v)
{
    for (int i = 0; i < 4; ++i)
        b.push_back(static_cast<unsigned char>((v >> (8 * i)) & 0xff));
}

void put_be32(std::vector<unsigned char> &b, uint32_t v)
{
    for (int i = 3; i >= 0; --i)
        b.push_back(static_cast<unsigned char>((v >> (8 * i)) & 0xff));
}

// A PC2 file image: header fields as given, then `data` floats.
std::vector<unsigned char> pc2_image(int32_t version, int32_t points, float start, float rate,
                                     int32_t samples, const std::vector<float> &data)
{
    std::vector<unsigned char> b;
    b.reserve(32 + 4 * data.size());
    for (char c : std::string("POINTCACHE2", 12))  // 11 letters and the NUL
        b.push_back(static_cast<unsigned char>(c));
    put_le32(b, static_cast<uint32_t>(version));
    put_le32(b, static_cast<uint32_t>(points));
    put_le32(b, float_bits(start));
    put_le32(b, float_bits(rate));
    put_le32(b, static_cast<uint32_t>(samples));
    for (float f : data)
        put_le32(b, float_bits(f));
    return b;
}

// An MDD file image (big-endian).
std::vector<unsigned char> mdd_image(int32_t frames, int32_t points,
                                     const std::vector<float> &times,
                                     const std::vector<float> &data)
{
    std::vector<unsigned char> b;
    put_be32(b, static_cast<uint32_t>(frames));
    put_be32(b, static_cast<uint32_t>(points));
    for (float t : times)
        put_be32(b, float_bits(t));
    for (float f : data)
        put_be32(b, float_bits(f));
    return b;
}

std::vector<float> ramp(size_t n, float scale = 0.25f)
{
    std::vector<float> v(n);
    for (size_t i = 0; i < n; ++i)
        v[i] = static_cast<float>(i) * scale - 3.0f;
    return v;
}

struct Reader {
    stm_aio_reader *r = nullptr;
    ~Reader() { stm_aio_reader_close(r); }
};

struct Mesh {
    stm_aio_mesh m;
    Mesh() { std::memset(&m, 0, sizeof m); }
    ~Mesh() { stm_aio_mesh_free(&m); }
};

// Opens `path`, expecting failure with `status`; returns the message.
std::string open_error(const std::string &path, stm_aio_status expected,
                       stm_aio_format format = STM_AIO_FORMAT_AUTO)
{
    char err[512] = "unset";
    stm_aio_reader *r = reinterpret_cast<stm_aio_reader *>(&err); // must be reset to NULL
    stm_aio_status st = stm_aio_reader_open(&r, path.c_str(), format, err, sizeof err);
    CHECK(st == expected);
    CHECK(r == nullptr);
    stm_aio_reader_close(st == STM_AIO_OK ? r : nullptr);
    CHECK(std::strlen(err) > 0);
    return err;
}

// Opens `path` successfully, then reads every frame, expecting the read to fail.
std::string read_error(const std::string &path, stm_aio_status expected)
{
    char err[512];
    Reader rd;
    REQUIRE(stm_aio_reader_open(&rd.r, path.c_str(), STM_AIO_FORMAT_AUTO, err, sizeof err) ==
            STM_AIO_OK);
    size_t n = 3 * static_cast<size_t>(stm_aio_reader_num_vertices(rd.r));
    std::vector<float> buf(n * 4);
    stm_aio_status st = STM_AIO_OK;
    size_t got = 0;
    do {
        st = stm_aio_reader_read(rd.r, buf.data(), 4, &got, err, sizeof err);
    } while (st == STM_AIO_OK && got > 0);
    CHECK(st == expected);
    CHECK(std::strlen(err) > 0);
    return err;
}

std::string parse_error(const std::string &text)
{
    char err[512] = "";
    Mesh mesh;
    stm_aio_status st =
        stm_aio_parse_obj(text.data(), text.size(), "test.obj", &mesh.m, err, sizeof err);
    CHECK(st == STM_AIO_ERROR_FORMAT);
    CHECK(mesh.m.positions == nullptr);
    CHECK(mesh.m.num_vertices == 0);
    CHECK(std::strlen(err) > 0);
    return err;
}

bool contains(const std::string &haystack, const std::string &needle)
{
    return haystack.find(needle) != std::string::npos;
}

// PATH.XXXXXXXX.partial, 8 hexadecimal digits.
bool is_temporary_name_of(const std::string &name, const std::string &path)
{
    const std::string tail = ".partial";
    if (name.size() != path.size() + 1 + 8 + tail.size() || name.compare(0, path.size(), path) != 0 ||
        name[path.size()] != '.' || name.compare(name.size() - tail.size(), tail.size(), tail) != 0)
        return false;
    for (size_t i = path.size() + 1; i < path.size() + 9; ++i)
        if (!std::isxdigit(static_cast<unsigned char>(name[i])))
            return false;
    return true;
}

bool is_symlink(const std::string &p)
{
    struct stat sb;
    return lstat(p.c_str(), &sb) == 0 && S_ISLNK(sb.st_mode);
}

} // namespace

TEST_CASE("PC2 written by the streaming writer reads back identically", "[anim_io]")
{
    TempDir tmp;
    const uint32_t V = 5;
    const uint64_t F = 7;
    const std::string path = tmp.file("anim.pc2");
    std::vector<float> frames = ramp(3 * V * F);
    char err[512];

    stm_aio_pc2_writer *w = nullptr;
    REQUIRE(stm_aio_pc2_writer_open(&w, path.c_str(), V, F, 10.0f, 0.5f, err, sizeof err) ==
            STM_AIO_OK);
    // In two batches; only the partial file exists until close.
    REQUIRE(stm_aio_pc2_writer_write(w, frames.data(), 3, err, sizeof err) == STM_AIO_OK);
    REQUIRE(stm_aio_pc2_writer_write(w, frames.data() + 3 * 3 * V, 4, err, sizeof err) ==
            STM_AIO_OK);
    CHECK_FALSE(exists(path));
    const std::string partial = stm_aio_pc2_writer_temporary_path(w);
    CHECK(exists(partial));
    REQUIRE(stm_aio_pc2_writer_close(w, err, sizeof err) == STM_AIO_OK);
    CHECK(exists(path));
    CHECK_FALSE(exists(partial));
    CHECK(list_dir(tmp.path()) == std::vector<std::string>{"anim.pc2"});

    struct stat sb;
    REQUIRE(stat(path.c_str(), &sb) == 0);
    CHECK(static_cast<uint64_t>(sb.st_size) == 32 + 12 * V * F);

    Reader rd;
    REQUIRE(stm_aio_reader_open(&rd.r, path.c_str(), STM_AIO_FORMAT_AUTO, err, sizeof err) ==
            STM_AIO_OK);
    CHECK(stm_aio_reader_format(rd.r) == STM_AIO_FORMAT_PC2);
    CHECK(stm_aio_reader_num_vertices(rd.r) == V);
    CHECK(stm_aio_reader_num_frames(rd.r) == F);
    CHECK(stm_aio_reader_has_times(rd.r) == 1);
    CHECK(stm_aio_reader_frame_time(rd.r, 0) == 10.0);
    CHECK(stm_aio_reader_frame_time(rd.r, 3) == 11.5);
    float start = 0, rate = 0;
    CHECK(stm_aio_reader_pc2_timing(rd.r, &start, &rate) == 1);
    CHECK(start == 10.0f);
    CHECK(rate == 0.5f);
    CHECK(stm_aio_reader_mesh(rd.r) == nullptr);

    std::vector<float> back(3 * V * F, -1.0f);
    size_t got = 0, total = 0;
    // Read in uneven batches: 4, then 3, then 0 at the end.
    REQUIRE(stm_aio_reader_read(rd.r, back.data(), 4, &got, err, sizeof err) == STM_AIO_OK);
    CHECK(got == 4);
    total += got;
    REQUIRE(stm_aio_reader_read(rd.r, back.data() + 3 * V * total, 4, &got, err, sizeof err) ==
            STM_AIO_OK);
    CHECK(got == 3);
    total += got;
    REQUIRE(stm_aio_reader_read(rd.r, back.data(), 4, &got, err, sizeof err) == STM_AIO_OK);
    CHECK(got == 0);
    CHECK(total == F);
    CHECK(back == frames);

    // Seeking back gives the same frame again.
    REQUIRE(stm_aio_reader_seek(rd.r, 5, err, sizeof err) == STM_AIO_OK);
    CHECK(stm_aio_reader_tell(rd.r) == 5);
    std::vector<float> one(3 * V);
    REQUIRE(stm_aio_reader_read(rd.r, one.data(), 1, &got, err, sizeof err) == STM_AIO_OK);
    CHECK(got == 1);
    CHECK(std::vector<float>(frames.begin() + 5 * 3 * V, frames.begin() + 6 * 3 * V) == one);
    CHECK(stm_aio_reader_seek(rd.r, F + 1, err, sizeof err) == STM_AIO_ERROR_INVALID_ARGUMENT);
}

TEST_CASE("PC2 writer leaves no output on failure or abort", "[anim_io]")
{
    TempDir tmp;
    const std::string path = tmp.file("out.pc2");
    std::vector<float> frame = ramp(3 * 4);
    char err[512];
    stm_aio_pc2_writer *w = nullptr;

    SECTION("abort")
    {
        REQUIRE(stm_aio_pc2_writer_open(&w, path.c_str(), 4, 2, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_write(w, frame.data(), 1, err, sizeof err) == STM_AIO_OK);
        stm_aio_pc2_writer_abort(w);
    }
    SECTION("close before every announced frame is written")
    {
        REQUIRE(stm_aio_pc2_writer_open(&w, path.c_str(), 4, 2, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_write(w, frame.data(), 1, err, sizeof err) == STM_AIO_OK);
        CHECK(stm_aio_pc2_writer_close(w, err, sizeof err) != STM_AIO_OK);
        CHECK(contains(err, "1 of the 2"));
    }
    SECTION("more frames than announced")
    {
        REQUIRE(stm_aio_pc2_writer_open(&w, path.c_str(), 4, 0, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        CHECK(stm_aio_pc2_writer_write(w, frame.data(), 1, err, sizeof err) ==
              STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(std::strlen(err) > 0);
        CHECK(stm_aio_pc2_writer_close(w, err, sizeof err) != STM_AIO_OK);
    }
    SECTION("a NaN coordinate")
    {
        frame[7] = std::numeric_limits<float>::quiet_NaN();
        REQUIRE(stm_aio_pc2_writer_open(&w, path.c_str(), 4, 1, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        CHECK(stm_aio_pc2_writer_write(w, frame.data(), 1, err, sizeof err) ==
              STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(contains(err, "vertex 2"));
        CHECK(stm_aio_pc2_writer_close(w, err, sizeof err) != STM_AIO_OK);
    }
    SECTION("an unwritable place")
    {
        std::string bad = tmp.file("no/such/dir/out.pc2");
        CHECK(stm_aio_pc2_writer_open(&w, bad.c_str(), 4, 1, 0, 1, err, sizeof err) ==
              STM_AIO_ERROR_IO);
        CHECK(w == nullptr);
        CHECK(contains(err, "no/such/dir"));
    }
    stm_aio_pc2_writer_abort(nullptr);
    CHECK(list_dir(tmp.path()).empty());
}

TEST_CASE("PC2 writer: megabytes in uneven batches are the frames' little-endian bytes and "
          "a NaN in a later frame of a batch fails it with that frame",
          "[anim_io]")
{
    // 30000 vertices x 13 frames (4.7 MB): batches of 5, 1, 7 frames, so the writer
    // starts the disk's writing (every MiB) in the middle of the file and at its end.
    TempDir tmp;
    const uint32_t V = 30000;
    const uint64_t F = 13;
    const std::string path = tmp.file("big.pc2");
    std::vector<float> frames(3 * (size_t)V * F);
    for (size_t i = 0; i < frames.size(); ++i)
        frames[i] = (float)((double)(i % 9973) * 0.37 - 1000.0) * (i % 2 ? 1e-30f : 1e30f);
    frames[11] = -0.0f;
    frames[12] = std::numeric_limits<float>::denorm_min();
    frames[13] = std::numeric_limits<float>::max();
    frames[14] = -std::numeric_limits<float>::max();
    char err[512];
    stm_aio_pc2_writer *w = nullptr;
    REQUIRE(stm_aio_pc2_writer_open(&w, path.c_str(), V, F, 0, 1, err, sizeof err) ==
            STM_AIO_OK);
    const size_t per = 3 * (size_t)V;
    REQUIRE(stm_aio_pc2_writer_write(w, frames.data(), 5, err, sizeof err) == STM_AIO_OK);
    REQUIRE(stm_aio_pc2_writer_write(w, frames.data() + 5 * per, 1, err, sizeof err) ==
            STM_AIO_OK);
    REQUIRE(stm_aio_pc2_writer_write(w, frames.data() + 6 * per, 7, err, sizeof err) ==
            STM_AIO_OK);
    REQUIRE(stm_aio_pc2_writer_close(w, err, sizeof err) == STM_AIO_OK);

    FILE *fp = std::fopen(path.c_str(), "rb");
    REQUIRE(fp);
    std::vector<unsigned char> bytes(32 + 4 * frames.size() + 1);
    size_t got = std::fread(bytes.data(), 1, bytes.size(), fp);
    std::fclose(fp);
    REQUIRE(got == 32 + 4 * frames.size());
    size_t mismatches = 0;
    for (size_t i = 0; i < frames.size(); ++i) {
        uint32_t u;
        std::memcpy(&u, &frames[i], 4);
        const unsigned char *b = bytes.data() + 32 + 4 * i;
        uint32_t le = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 |
                      (uint32_t)b[3] << 24;
        mismatches += le != u;
    }
    CHECK(mismatches == 0);

    // A NaN in the third frame of a batch of four: the error names frame 2 (counted
    // over the file), and nothing is left.
    std::vector<float> bad(frames.begin(), frames.begin() + 4 * per);
    bad[2 * per + 3 * 777 + 1] = std::numeric_limits<float>::quiet_NaN();
    const std::string path2 = tmp.file("bad.pc2");
    REQUIRE(stm_aio_pc2_writer_open(&w, path2.c_str(), V, 4, 0, 1, err, sizeof err) ==
            STM_AIO_OK);
    CHECK(stm_aio_pc2_writer_write(w, bad.data(), 4, err, sizeof err) ==
          STM_AIO_ERROR_INVALID_ARGUMENT);
    CHECK(contains(err, "frame 2, vertex 777: non-finite y"));
    CHECK(stm_aio_pc2_writer_close(w, err, sizeof err) != STM_AIO_OK);
    CHECK(list_dir(tmp.path()) == std::vector<std::string>{"big.pc2"});
}

TEST_CASE("The finiteness test of frames to write flags NaN and both infinities at any "
          "place, and nothing finite",
          "[anim_io]")
{
    const float finite[] = {0.0f, -0.0f, 1.0f, -3.5e-41f /* subnormal */,
                            std::numeric_limits<float>::denorm_min(),
                            std::numeric_limits<float>::min(),
                            std::numeric_limits<float>::max(),
                            -std::numeric_limits<float>::max()};
    const float bad[] = {std::numeric_limits<float>::quiet_NaN(),
                         -std::numeric_limits<float>::quiet_NaN(),
                         std::numeric_limits<float>::signaling_NaN(),
                         std::numeric_limits<float>::infinity(),
                         -std::numeric_limits<float>::infinity()};
    // Every length up to 67 (the vector loop's tails), every place.
    for (size_t n = 1; n <= 67; ++n) {
        std::vector<float> x(n);
        for (size_t i = 0; i < n; ++i)
            x[i] = finite[i % 8];
        CHECK(stm_aio__any_non_finite(x.data(), n) == 0);
        for (size_t at = 0; at < n; ++at)
            for (float b : bad) {
                float keep = x[at];
                x[at] = b;
                CHECK(stm_aio__any_non_finite(x.data(), n) == 1);
                x[at] = keep;
            }
    }
    CHECK(stm_aio__any_non_finite(nullptr, 0) == 0);
}

TEST_CASE("MDD written big-endian by hand is read with its times", "[anim_io]")
{
    TempDir tmp;
    const int32_t V = 3, F = 4;
    std::vector<float> times = {0.0f, 0.04f, 0.08f, 0.12f};
    std::vector<float> data = ramp(3 * V * F, 0.5f);
    const std::string path = tmp.file("anim.mdd");
    write_bytes(path, mdd_image(F, V, times, data));
    char err[512];
    Reader rd;
    REQUIRE(stm_aio_reader_open(&rd.r, path.c_str(), STM_AIO_FORMAT_AUTO, err, sizeof err) ==
            STM_AIO_OK);
    CHECK(stm_aio_reader_format(rd.r) == STM_AIO_FORMAT_MDD);
    CHECK(stm_aio_reader_num_vertices(rd.r) == static_cast<uint32_t>(V));
    CHECK(stm_aio_reader_num_frames(rd.r) == static_cast<uint64_t>(F));
    CHECK(stm_aio_reader_has_times(rd.r) == 1);
    for (int f = 0; f < F; ++f)
        CHECK(stm_aio_reader_frame_time(rd.r, static_cast<uint64_t>(f)) ==
              static_cast<double>(times[static_cast<size_t>(f)]));
    CHECK(stm_aio_reader_pc2_timing(rd.r, nullptr, nullptr) == 0);
    std::vector<float> back(data.size());
    size_t got = 0;
    REQUIRE(stm_aio_reader_read(rd.r, back.data(), 10, &got, err, sizeof err) == STM_AIO_OK);
    CHECK(got == static_cast<size_t>(F));
    CHECK(back == data);

    // Seek to frame 2 and read it again.
    REQUIRE(stm_aio_reader_seek(rd.r, 2, err, sizeof err) == STM_AIO_OK);
    REQUIRE(stm_aio_reader_read(rd.r, back.data(), 1, &got, err, sizeof err) == STM_AIO_OK);
    CHECK(got == 1);
    CHECK(back[0] == data[2 * 3 * V]);

    // The explicit format works on any extension.
    const std::string other = tmp.file("anim.bin");
    write_bytes(other, mdd_image(F, V, times, data));
    Reader rd2;
    REQUIRE(stm_aio_reader_open(&rd2.r, other.c_str(), STM_AIO_FORMAT_MDD, err, sizeof err) ==
            STM_AIO_OK);
    CHECK(stm_aio_reader_num_frames(rd2.r) == static_cast<uint64_t>(F));
}

TEST_CASE("MDD writer gives the bytes of the format and leaves nothing on failure",
          "[anim_io]")
{
    TempDir tmp;
    const int32_t V = 3, F = 4;
    std::vector<float> times = {0.0f, 0.25f, 0.5f, 2.0f};
    std::vector<float> data = ramp(3 * V * F, 0.5f);
    const std::string path = tmp.file("out.mdd"), byhand = tmp.file("hand.mdd");
    char err[512];
    REQUIRE(stm_aio_write_mdd(path.c_str(), V, F, data.data(), times.data(), err, sizeof err) ==
            STM_AIO_OK);
    CHECK(list_dir(tmp.path()) == std::vector<std::string>{"out.mdd"});
    write_bytes(byhand, mdd_image(F, V, times, data));
    CHECK(stmtest::read_file(path) == stmtest::read_file(byhand));

    // NaN coordinates or times, no frames: an error and no file at all.
    const std::string bad = tmp.file("bad.mdd");
    std::vector<float> nan_data = data;
    nan_data[7] = std::numeric_limits<float>::quiet_NaN();
    CHECK(stm_aio_write_mdd(bad.c_str(), V, F, nan_data.data(), nullptr, err, sizeof err) ==
          STM_AIO_ERROR_INVALID_ARGUMENT);
    std::vector<float> nan_times = times;
    nan_times[2] = std::numeric_limits<float>::infinity();
    CHECK(stm_aio_write_mdd(bad.c_str(), V, F, data.data(), nan_times.data(), err,
                            sizeof err) == STM_AIO_ERROR_INVALID_ARGUMENT);
    CHECK(contains(err, "frame 2"));
    CHECK(stm_aio_write_mdd(bad.c_str(), V, 0, data.data(), nullptr, err, sizeof err) ==
          STM_AIO_ERROR_INVALID_ARGUMENT);
    CHECK_FALSE(exists(bad));
    CHECK_FALSE(exists(bad + ".partial"));
}

TEST_CASE("OBJ parser keeps polygons and understands slashes and negative indices",
          "[anim_io]")
{
    const std::string text =
        "# a comment\r\n"
        "mtllib x.mtl\n"
        "o thing\n"
        "v 0 0 0\n"
        "v 1 0 0 1.0\n"            // w is ignored
        "v 1 1 0 0.5 0.5 0.5\n"    // vertex colours are ignored
        "v 0 1 0\r\n"
        "vt 0 0\nvt 1 0\nvt 1 1\n"
        "vn 0 0 1\n"
        "v 2 0 0\n"
        "v 2 1 -1.5e0   # trailing comment\n"
        "  v\t3 0.5 +2\n"
        "s off\n"
        "usemtl m\n"
        "f 1/1/1 2/2/1 3/3/1\n"    // triangle with slashes
        "f 1//1 3//1 4//1 -6\n"    // quad, 'i//n' and a relative index (vertex 2)
        "f -6 -3 -2 -1 3\n"        // pentagon from relative indices: 2 5 6 7 3
        "l 1 2\n"
        "f 2 5 6\n";
    char err[512];
    Mesh mesh;
    REQUIRE(stm_aio_parse_obj(text.data(), text.size(), "poly.obj", &mesh.m, err, sizeof err) ==
            STM_AIO_OK);
    CHECK(std::string(err).empty());
    const stm_aio_mesh &m = mesh.m;
    REQUIRE(m.num_vertices == 7);
    CHECK(m.positions[3 * 6 + 0] == 3.0f);
    CHECK(m.positions[3 * 6 + 1] == 0.5f);
    CHECK(m.positions[3 * 6 + 2] == 2.0f);
    CHECK(m.positions[3 * 5 + 2] == -1.5f);
    REQUIRE(m.num_cells == 4);
    CHECK(m.cell_types[0] == 5);
    CHECK(m.cell_types[1] == 9);
    CHECK(m.cell_types[2] == 7);
    CHECK(m.cell_types[3] == 5);
    std::vector<uint32_t> offsets(m.cell_offsets, m.cell_offsets + 5);
    CHECK(offsets == std::vector<uint32_t>{0, 3, 7, 12, 15});
    std::vector<uint32_t> conn(m.connectivity, m.connectivity + 15);
    CHECK(conn == std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 1, 1, 4, 5, 6, 2, 1, 4, 5});
}

TEST_CASE("OBJ file with no faces is a point cloud and a file read from disk gives the path",
          "[anim_io]")
{
    TempDir tmp;
    const std::string path = tmp.file("cloud.obj");
    write_text(path, "v 1 2 3\nv 4 5 6");  // no final newline
    char err[512];
    Mesh mesh;
    REQUIRE(stm_aio_read_obj(path.c_str(), &mesh.m, err, sizeof err) == STM_AIO_OK);
    CHECK(mesh.m.num_vertices == 2);
    CHECK(mesh.m.num_cells == 0);
    CHECK(mesh.m.cell_offsets[0] == 0);
    CHECK(mesh.m.positions[5] == 6.0f);

    write_text(path, "v 1 2 3\nf 1 2 3\n");
    Mesh bad;
    CHECK(stm_aio_read_obj(path.c_str(), &bad.m, err, sizeof err) == STM_AIO_ERROR_FORMAT);
    CHECK(contains(err, path + ":2:"));

    CHECK(stm_aio_read_obj(tmp.file("missing.obj").c_str(), &bad.m, err, sizeof err) ==
          STM_AIO_ERROR_IO);
    CHECK(contains(err, "missing.obj"));
}

TEST_CASE("Malformed OBJ text gives a format error with the line", "[anim_io]")
{
    CHECK(contains(parse_error("v 1 2 x\n"), "test.obj:1:"));
    CHECK(contains(parse_error("v 1 2 3\nv 1 2\n"), "test.obj:2:"));
    CHECK(contains(parse_error("v 1 2 3junk\n"), "malformed number"));
    CHECK(contains(parse_error("v nan 0 0\n"), "non-finite"));
    CHECK(contains(parse_error("v 0 inf 0\n"), "non-finite"));
    CHECK(contains(parse_error("v 0 0 1e999\n"), "non-finite"));
    CHECK(contains(parse_error("v 0 0 1e300\n"), "non-finite")); // overflows float
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    CHECK(contains(parse_error(tri + "f 1 2 0\n"), "index 0"));
    CHECK(contains(parse_error(tri + "f 1 2 4\n"), "test.obj:4: face index 4 out of range"));
    CHECK(contains(parse_error(tri + "f 1 2 99999999999999999999\n"), "out of range"));
    CHECK(contains(parse_error(tri + "f -4 1 2\n"), "relative face index -4"));
    CHECK(contains(parse_error(tri + "f 1 2\n"), "at least 3"));
    CHECK(contains(parse_error(tri + "f 1/a 2 3\n"), "malformed face index"));
    CHECK(contains(parse_error(tri + "f 1/1/1/1 2 3\n"), "malformed face index"));
    CHECK(contains(parse_error(tri + "f 1.5 2 3\n"), "malformed face index"));
    CHECK(contains(parse_error(""), "no vertices"));
    CHECK(contains(parse_error("# only a comment\nvn 0 0 1\n"), "no vertices"));
    CHECK(contains(parse_error(std::string("v 0 0 0\0\n", 9)), "NUL"));
    // A face before the vertices it uses is fine; one beyond the end is not.
    char err[256];
    Mesh ok;
    const std::string forward = "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n";
    CHECK(stm_aio_parse_obj(forward.data(), forward.size(), nullptr, &ok.m, err, sizeof err) ==
          STM_AIO_OK);
    CHECK(contains(parse_error("f 1 2 4\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"), "test.obj:1:"));
}

TEST_CASE("A UTF-8 byte order mark is skipped at the start and invisible bytes elsewhere are an "
          "error naming the line (issue 19 row 6)",
          "[anim_io]")
{
    const std::string bom = "\xEF\xBB\xBF";
    const std::string quad = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n";
    char err[512];
    // At the start of the text (in memory and on disk), the first 'v' line counts.
    Mesh plain, marked;
    REQUIRE(stm_aio_parse_obj(quad.data(), quad.size(), "a.obj", &plain.m, err, sizeof err) ==
            STM_AIO_OK);
    const std::string with_bom = bom + quad;
    REQUIRE(stm_aio_parse_obj(with_bom.data(), with_bom.size(), "b.obj", &marked.m, err,
                              sizeof err) == STM_AIO_OK);
    REQUIRE(marked.m.num_vertices == 4);
    REQUIRE(marked.m.num_cells == 1);
    CHECK(std::vector<float>(marked.m.positions, marked.m.positions + 12) ==
          std::vector<float>(plain.m.positions, plain.m.positions + 12));
    CHECK(std::vector<uint32_t>(marked.m.connectivity, marked.m.connectivity + 4) ==
          std::vector<uint32_t>{0, 1, 3, 2});
    TempDir tmp;
    write_text(tmp.file("bom.obj"), with_bom);
    Mesh from_disk;
    REQUIRE(stm_aio_read_obj(tmp.file("bom.obj").c_str(), &from_disk.m, err, sizeof err) ==
            STM_AIO_OK);
    CHECK(from_disk.m.num_vertices == 4);
    // Only the mark itself is skipped: the line numbers stay those of the file.
    CHECK(contains(parse_error(bom + "v 0 0 0\nv 1 x 0\n"), "test.obj:2:"));

    // Elsewhere, a keyword carrying invisible or non-ASCII bytes is a damaged record:
    // ignoring it would drop a vertex and shift every face index after it.
    std::string msg = parse_error("v 0 0 0\n" + bom + "v 1 0 0\nv 0 1 0\nf 1 2 3\n");
    CHECK(contains(msg, "test.obj:2:"));
    CHECK(contains(msg, "\\xEF\\xBB\\xBFv"));
    CHECK(contains(msg, "byte order mark"));
    CHECK(contains(parse_error("v 0 0 0\n\xC2\xA0v 1 0 0\n"), "test.obj:2:"));      // no-break space
    CHECK(contains(parse_error("v 0 0 0\n\xE2\x80\x8B" "f 1 1 1\n"), "test.obj:2:")); // zero-width
    CHECK(contains(parse_error("v 0 0 0\n\x01v 1 0 0\n"), "test.obj:2:"));           // control byte
    CHECK(contains(parse_error("v 0 0 0\n" + bom + " v 1 0 0\n"), "test.obj:2:"));    // then a space
    // 'v' or 'f' glued to a number.
    CHECK(contains(parse_error("v 0 0 0\nv1 0 0\n"), "test.obj:2: malformed record 'v1'"));
    CHECK(contains(parse_error("v 0 0 0\nv-1 0 0\n"), "no space after 'v'"));
    CHECK(contains(parse_error("v 0 0 0\nf1 1 1\n"), "no space after 'f'"));

    // What is still ignored: unknown keywords of letters, digits and '_' (vt, cstype,
    // an exporter's own records), and lines with nothing visible on them (a stray mark
    // before a comment, the DOS end-of-file byte 0x1A).
    const std::string ignored = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvendor_ext 1 2\nvt 0 0\n" + bom +
                                "# comment\n\xC2\xA0\nf 1 2 3\n\x1A\n";
    Mesh kept;
    REQUIRE(stm_aio_parse_obj(ignored.data(), ignored.size(), "c.obj", &kept.m, err,
                              sizeof err) == STM_AIO_OK);
    CHECK(kept.m.num_vertices == 3);
    CHECK(kept.m.num_cells == 1);
}

TEST_CASE("OBJ reading takes regular files only, up to STM_AIO_OBJ_MAX_BYTES, and fails "
          "at once otherwise (issue 19 row 12)",
          "[anim_io]")
{
    TempDir tmp;
    char err[512];
    Mesh mesh;
    // A FIFO is refused before it is opened (opening it for reading would wait for a
    // writer), as is a device (/dev/zero would be read until memory runs out) and a
    // directory; each message names the path and what it is.
    const std::string fifo = tmp.file("pipe.obj");
    REQUIRE(mkfifo(fifo.c_str(), 0666) == 0);
    CHECK(stm_aio_read_obj(fifo.c_str(), &mesh.m, err, sizeof err) == STM_AIO_ERROR_IO);
    CHECK(contains(err, fifo + " is not a regular file (a FIFO)"));
    CHECK(stm_aio_read_obj("/dev/zero", &mesh.m, err, sizeof err) == STM_AIO_ERROR_IO);
    CHECK(contains(err, "/dev/zero is not a regular file (a character device)"));
    CHECK(stm_aio_read_obj(tmp.path().c_str(), &mesh.m, err, sizeof err) == STM_AIO_ERROR_IO);
    CHECK(contains(err, "is not a regular file (a directory)"));
    // The same for the animation reader, whatever the format: a FIFO named .pc2, .mdd,
    // .obj or with no extension never blocks.
    for (const char *name : {"pipe.pc2", "pipe.mdd", "pipe"}) {
        REQUIRE(mkfifo(tmp.file(name).c_str(), 0666) == 0);
        CHECK(contains(open_error(tmp.file(name), STM_AIO_ERROR_IO), "(a FIFO)"));
    }
    CHECK(contains(open_error(fifo, STM_AIO_ERROR_IO), "(a FIFO)"));
    CHECK(contains(open_error("/dev/zero", STM_AIO_ERROR_IO, STM_AIO_FORMAT_PC2),
                   "(a character device)"));

    // Larger than the limit: refused from its size, before anything is read (a sparse
    // file of 4 GiB + 1 bytes takes no disk space and no time).
    const std::string big = tmp.file("big.obj");
    write_text(big, "v 0 0 0\n");
    REQUIRE(truncate(big.c_str(), static_cast<off_t>(STM_AIO_OBJ_MAX_BYTES + 1)) == 0);
    CHECK(stm_aio_read_obj(big.c_str(), &mesh.m, err, sizeof err) == STM_AIO_ERROR_UNSUPPORTED);
    CHECK(contains(err, big + " is too large for an OBJ file: 4294967297 bytes, the limit is "
                              "4 GiB"));
    CHECK(mesh.m.positions == nullptr);
    // At the limit exactly, a file is read (here with a small limit).
    const std::string tri = tmp.file("tri.obj");
    const std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    write_text(tri, text);
    REQUIRE(stm_aio__read_obj_limited(tri.c_str(), text.size(), &mesh.m, err, sizeof err) ==
            STM_AIO_OK);
    CHECK(mesh.m.num_vertices == 3);
    Mesh over;
    CHECK(stm_aio__read_obj_limited(tri.c_str(), text.size() - 1, &over.m, err, sizeof err) ==
          STM_AIO_ERROR_UNSUPPORTED);
    CHECK(contains(err, "the limit is 31 bytes"));

    // A file that is certainly not OBJ text says what it is (issue 19 row 12).
    write_bytes(tmp.file("cache.obj"), pc2_image(1, 1, 0, 1, 1, {1, 2, 3}));
    Mesh bad;
    CHECK(stm_aio_read_obj(tmp.file("cache.obj").c_str(), &bad.m, err, sizeof err) ==
          STM_AIO_ERROR_FORMAT);
    CHECK(contains(err, "cache.obj is a PC2 point cache, not an OBJ file"));
    const std::string stm_magic("\x89STM\r\n\x1a\n\x01\x00", 10);
    CHECK(contains(parse_error(stm_magic), "test.obj is a .stm file, not an OBJ file"));
    CHECK(contains(parse_error(std::string("\x00\x00\x01\x90", 4)), "test.obj:1: unexpected NUL"));
}

TEST_CASE("Malformed PC2 files give a format error with a message", "[anim_io]")
{
    TempDir tmp;
    const std::string path = tmp.file("bad.pc2");
    const std::vector<float> two = ramp(3 * 2 * 2); // 2 points, 2 samples

    write_bytes(path, {});
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "too short"));
    {
        std::vector<unsigned char> b = pc2_image(1, 2, 0, 1, 2, two);
        b[0] = 'X';
        write_bytes(path, b);
        CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "signature"));
    }
    write_bytes(path, pc2_image(2, 2, 0, 1, 2, two));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "version 2"));
    write_bytes(path, pc2_image(1, 0, 0, 1, 2, two));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "point count 0"));
    write_bytes(path, pc2_image(1, -5, 0, 1, 2, two));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "point count -5"));
    write_bytes(path, pc2_image(1, 2, 0, 1, -1, two));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "sample count -1"));
    write_bytes(path, pc2_image(1, 2, 0, std::numeric_limits<float>::quiet_NaN(), 2, two));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "non-finite"));
    write_bytes(path, pc2_image(1, 2, 0, 1, 3, two));  // one sample missing
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "truncated"));
    {
        std::vector<unsigned char> b = pc2_image(1, 2, 0, 1, 2, two);
        b.pop_back();  // last float cut
        write_bytes(path, b);
        CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "truncated"));
    }
    write_bytes(path, pc2_image(1, 2, 0, 1, 1, two));  // data for 2 samples, header says 1
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "after the 1 announced"));
    // Absurd counts: 2^31-1 samples of 2^31-1 points in a tiny file.
    write_bytes(path, pc2_image(1, 0x7fffffff, 0, 1, 0x7fffffff, two));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "truncated"));

    // NaN and Inf are found while reading, with frame and vertex.
    std::vector<float> nan_data = two;
    nan_data[3 * 2 + 3 + 1] = std::numeric_limits<float>::quiet_NaN();  // frame 1, vertex 1, y
    write_bytes(path, pc2_image(1, 2, 0, 1, 2, nan_data));
    std::string msg = read_error(path, STM_AIO_ERROR_FORMAT);
    CHECK(contains(msg, "frame 1, vertex 1"));
    CHECK(contains(msg, "NaN"));
    std::vector<float> inf_data = two;
    inf_data[2] = -std::numeric_limits<float>::infinity();  // frame 0, vertex 0, z
    write_bytes(path, pc2_image(1, 2, 0, 1, 2, inf_data));
    CHECK(contains(read_error(path, STM_AIO_ERROR_FORMAT), "frame 0, vertex 0: non-finite z"));

    // A missing file is an I/O error naming the file.
    CHECK(contains(open_error(tmp.file("missing.pc2"), STM_AIO_ERROR_IO), "missing.pc2"));
    // A directory given as PC2 is not a regular file.
    CHECK(contains(open_error(tmp.path(), STM_AIO_ERROR_IO, STM_AIO_FORMAT_PC2),
                   "not a regular file"));
}

TEST_CASE("Malformed MDD files give a format error with a message", "[anim_io]")
{
    TempDir tmp;
    const std::string path = tmp.file("bad.mdd");
    const std::vector<float> times = {0, 1};
    const std::vector<float> data = ramp(3 * 2 * 2);

    write_bytes(path, {0, 0, 0});
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "too short"));
    write_bytes(path, mdd_image(-1, 2, times, data));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "frame count -1"));
    write_bytes(path, mdd_image(2, 0, times, data));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "point count 0"));
    write_bytes(path, mdd_image(3, 2, {0, 1, 2}, data));  // a frame missing
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "truncated"));
    write_bytes(path, mdd_image(0x7fffffff, 0x7fffffff, times, data));  // absurd
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "truncated"));
    write_bytes(path, mdd_image(2, 1, times, data));  // twice too much data
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "malformed MDD header"));
    write_bytes(path, mdd_image(2, 2, {0, std::numeric_limits<float>::infinity()}, data));
    CHECK(contains(open_error(path, STM_AIO_ERROR_FORMAT), "time of frame 1"));
    // Little-endian data read as MDD: absurd counts.
    write_bytes(path, pc2_image(1, 2, 0, 1, 2, data));
    CHECK(open_error(path, STM_AIO_ERROR_FORMAT).size() > 0);

    std::vector<float> nan_data = data;
    nan_data[3 * 2 + 0] = std::numeric_limits<float>::quiet_NaN();  // frame 1, vertex 0, x
    write_bytes(path, mdd_image(2, 2, times, nan_data));
    CHECK(contains(read_error(path, STM_AIO_ERROR_FORMAT), "frame 1, vertex 0: non-finite x"));
}

TEST_CASE("Unknown or missing inputs give a clear error", "[anim_io]")
{
    TempDir tmp;
    write_text(tmp.file("notes.txt"), "hello\n");
    CHECK(contains(open_error(tmp.file("notes.txt"), STM_AIO_ERROR_FORMAT),
                   "unknown animation format"));
    CHECK(contains(open_error(tmp.file("nothing.xyz"), STM_AIO_ERROR_IO), "nothing.xyz"));
    CHECK(contains(open_error(tmp.file("nothing.mdd"), STM_AIO_ERROR_IO), "nothing.mdd"));

    // A PC2 under another extension is recognised by its signature.
    write_bytes(tmp.file("cache.dat"), pc2_image(1, 1, 0, 1, 1, {1, 2, 3}));
    Reader rd;
    char err[256];
    REQUIRE(stm_aio_reader_open(&rd.r, tmp.file("cache.dat").c_str(), STM_AIO_FORMAT_AUTO, err,
                                sizeof err) == STM_AIO_OK);
    CHECK(stm_aio_reader_format(rd.r) == STM_AIO_FORMAT_PC2);
}

TEST_CASE("OBJ sequences are read in natural order from a directory or a glob",
          "[anim_io]")
{
    TempDir tmp;
    const std::string dir = tmp.file("frames");
    REQUIRE(mkdir(dir.c_str(), 0777) == 0);
    // Vertex 0's x coordinate holds the frame number; names sort naturally 2 < 10.
    const int numbers[] = {1, 2, 10, 11, 3};
    for (int k : numbers) {
        write_text(dir + "/f" + std::to_string(k) + ".obj",
                   "v " + std::to_string(k) + " 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n");
    }
    write_text(dir + "/readme.txt", "not a frame\n");
    write_text(dir + "/.hidden.obj", "garbage\n");
    const float expected[] = {1, 2, 3, 10, 11};

    for (const std::string &source : {dir, dir + "/", dir + "/f*.obj"}) {
        char err[512];
        Reader rd;
        REQUIRE(stm_aio_reader_open(&rd.r, source.c_str(), STM_AIO_FORMAT_AUTO, err,
                                    sizeof err) == STM_AIO_OK);
        CHECK(stm_aio_reader_format(rd.r) == STM_AIO_FORMAT_OBJ_SEQUENCE);
        CHECK(stm_aio_reader_num_frames(rd.r) == 5);
        CHECK(stm_aio_reader_num_vertices(rd.r) == 4);
        CHECK(stm_aio_reader_has_times(rd.r) == 0);
        CHECK(stm_aio_reader_frame_time(rd.r, 3) == 3.0);
        const stm_aio_mesh *mesh = stm_aio_reader_mesh(rd.r);
        REQUIRE(mesh != nullptr);
        CHECK(mesh->num_cells == 1);
        CHECK(mesh->cell_types[0] == 9);
        std::vector<float> buf(3 * 4 * 5);
        size_t got = 0;
        REQUIRE(stm_aio_reader_read(rd.r, buf.data(), 5, &got, err, sizeof err) == STM_AIO_OK);
        REQUIRE(got == 5);
        for (int f = 0; f < 5; ++f)
            CHECK(buf[static_cast<size_t>(12 * f)] == expected[f]);
    }

    // A single existing .obj file is a one-frame sequence.
    char err[512];
    Reader one;
    REQUIRE(stm_aio_reader_open(&one.r, (dir + "/f3.obj").c_str(), STM_AIO_FORMAT_AUTO, err,
                                sizeof err) == STM_AIO_OK);
    CHECK(stm_aio_reader_num_frames(one.r) == 1);
}

TEST_CASE("OBJ sequence frames that differ from the first are rejected naming the file",
          "[anim_io]")
{
    TempDir tmp;
    const std::string dir = tmp.file("frames");
    REQUIRE(mkdir(dir.c_str(), 0777) == 0);
    const std::string quad = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n";
    write_text(dir + "/frame_000.obj", quad);
    write_text(dir + "/frame_001.obj", quad);

    SECTION("vertex count")
    {
        write_text(dir + "/frame_002.obj", quad + "v 5 5 5\n");
        std::string msg = read_error(dir, STM_AIO_ERROR_MISMATCH);
        CHECK(contains(msg, "frame_002.obj"));
        CHECK(contains(msg, "5 vertices"));
    }
    SECTION("faces")
    {
        write_text(dir + "/frame_002.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n");
        std::string msg = read_error(dir, STM_AIO_ERROR_MISMATCH);
        CHECK(contains(msg, "frame_002.obj"));
        CHECK(contains(msg, "face 0"));
    }
    SECTION("face count")
    {
        write_text(dir + "/frame_002.obj", quad + "f 1 2 3\n");
        CHECK(contains(read_error(dir, STM_AIO_ERROR_MISMATCH), "frame_002.obj: 2 faces"));
    }
    SECTION("malformed later frame")
    {
        write_text(dir + "/frame_002.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n");
        CHECK(contains(read_error(dir, STM_AIO_ERROR_FORMAT), "frame_002.obj:2:"));
    }
    SECTION("empty directory and unmatched glob")
    {
        const std::string empty = tmp.file("empty");
        REQUIRE(mkdir(empty.c_str(), 0777) == 0);
        CHECK(contains(open_error(empty, STM_AIO_ERROR_IO), "no .obj file"));
        CHECK(contains(open_error(empty + "/*.obj", STM_AIO_ERROR_IO), "no file matches"));
    }
}

TEST_CASE("OBJ directory writer round trip, and no output on failure", "[anim_io]")
{
    TempDir tmp;
    const uint32_t V = 5;
    const uint8_t types[] = {5, 9, 3};
    const uint32_t offsets[] = {0, 3, 7, 9};
    const uint32_t conn[] = {0, 1, 2, 1, 2, 3, 4, 0, 4};
    std::vector<float> frames = ramp(3 * V * 3, 0.123456789f);
    const std::string out = tmp.file("out");
    char err[512];

    stm_aio_obj_dir_writer *w = nullptr;
    REQUIRE(stm_aio_obj_dir_writer_open(&w, (out + "/").c_str(), V, 3, types, offsets, conn, 0,
                                        err, sizeof err) == STM_AIO_OK);
    REQUIRE(stm_aio_obj_dir_writer_write(w, frames.data(), 2, err, sizeof err) == STM_AIO_OK);
    REQUIRE(stm_aio_obj_dir_writer_write(w, frames.data() + 2 * 3 * V, 1, err, sizeof err) ==
            STM_AIO_OK);
    CHECK_FALSE(exists(out));
    REQUIRE(stm_aio_obj_dir_writer_close(w, err, sizeof err) == STM_AIO_OK);
    CHECK(exists(out + "/frame_00000.obj"));
    CHECK(exists(out + "/frame_00002.obj"));
    CHECK(list_dir(out).size() == 3);
    CHECK(list_dir(tmp.path()).size() == 1);  // no leftover temporary directory

    Reader rd;
    REQUIRE(stm_aio_reader_open(&rd.r, out.c_str(), STM_AIO_FORMAT_AUTO, err, sizeof err) ==
            STM_AIO_OK);
    REQUIRE(stm_aio_reader_num_frames(rd.r) == 3);
    const stm_aio_mesh *mesh = stm_aio_reader_mesh(rd.r);
    REQUIRE(mesh->num_cells == 2);  // the line cell is not a face
    CHECK(mesh->cell_types[1] == 9);
    std::vector<float> back(frames.size());
    size_t got = 0;
    REQUIRE(stm_aio_reader_read(rd.r, back.data(), 3, &got, err, sizeof err) == STM_AIO_OK);
    CHECK(got == 3);
    CHECK(back == frames);  // %.9g round-trips float32 exactly

    SECTION("a non-empty target is refused")
    {
        stm_aio_obj_dir_writer *w2 = nullptr;
        CHECK(stm_aio_obj_dir_writer_open(&w2, out.c_str(), V, 0, nullptr, nullptr, nullptr, 0,
                                          err, sizeof err) == STM_AIO_ERROR_IO);
        CHECK(contains(err, "not empty"));
        CHECK(w2 == nullptr);
    }
    SECTION("abort removes everything")
    {
        const std::string out2 = tmp.file("out2");
        stm_aio_obj_dir_writer *w2 = nullptr;
        REQUIRE(stm_aio_obj_dir_writer_open(&w2, out2.c_str(), V, 3, types, offsets, conn, 7,
                                            err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_obj_dir_writer_write(w2, frames.data(), 2, err, sizeof err) ==
                STM_AIO_OK);
        stm_aio_obj_dir_writer_abort(w2);
        CHECK(list_dir(tmp.path()).size() == 1);
    }
    SECTION("a NaN frame fails and close removes the partial directory")
    {
        const std::string out2 = tmp.file("out2");
        stm_aio_obj_dir_writer *w2 = nullptr;
        REQUIRE(stm_aio_obj_dir_writer_open(&w2, out2.c_str(), V, 0, nullptr, nullptr, nullptr,
                                            0, err, sizeof err) == STM_AIO_OK);
        std::vector<float> bad = frames;
        bad[3 * V + 4] = std::numeric_limits<float>::infinity();
        CHECK(stm_aio_obj_dir_writer_write(w2, bad.data(), 2, err, sizeof err) ==
              STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(contains(err, "frame 1, vertex 1"));
        CHECK(stm_aio_obj_dir_writer_close(w2, err, sizeof err) != STM_AIO_OK);
        CHECK(list_dir(tmp.path()).size() == 1);
    }
    SECTION("cells that OBJ cannot hold or that are out of range")
    {
        const uint8_t tet[] = {10};
        const uint32_t tet_off[] = {0, 4};
        const uint32_t tet_conn[] = {0, 1, 2, 3};
        stm_aio_obj_dir_writer *w2 = nullptr;
        CHECK(stm_aio_obj_dir_writer_open(&w2, tmp.file("tet").c_str(), V, 1, tet, tet_off,
                                          tet_conn, 0, err, sizeof err) ==
              STM_AIO_ERROR_UNSUPPORTED);
        CHECK(contains(err, "3D cells"));
        const uint32_t bad_conn[] = {0, 1, 5};
        const uint32_t tri_off[] = {0, 3};
        CHECK(stm_aio_obj_dir_writer_open(&w2, tmp.file("bad").c_str(), V, 1, nullptr,
                                          tri_off, bad_conn, 0, err, sizeof err) ==
              STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(contains(err, "vertex 5"));
        CHECK(list_dir(tmp.path()).size() == 1);
    }
}

TEST_CASE("A single OBJ frame is written atomically and reads back", "[anim_io]")
{
    TempDir tmp;
    const std::string path = tmp.file("one.obj");
    const float xyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1.5f, 1.25f, -0.5f, 2, 2, 2};
    const uint32_t offsets[] = {0, 5};
    const uint32_t conn[] = {0, 1, 3, 2, 4};
    char err[512];
    REQUIRE(stm_aio_write_obj(path.c_str(), 5, xyz, 1, nullptr, offsets, conn, err,
                              sizeof err) == STM_AIO_OK);
    CHECK_FALSE(exists(path + ".partial"));
    Mesh mesh;
    REQUIRE(stm_aio_read_obj(path.c_str(), &mesh.m, err, sizeof err) == STM_AIO_OK);
    CHECK(mesh.m.num_vertices == 5);
    REQUIRE(mesh.m.num_cells == 1);
    CHECK(mesh.m.cell_types[0] == 7);
    CHECK(std::vector<float>(mesh.m.positions, mesh.m.positions + 15) ==
          std::vector<float>(xyz, xyz + 15));
    CHECK(std::vector<uint32_t>(mesh.m.connectivity, mesh.m.connectivity + 5) ==
          std::vector<uint32_t>(conn, conn + 5));

    float nan_xyz[15];
    std::memcpy(nan_xyz, xyz, sizeof xyz);
    nan_xyz[4] = std::numeric_limits<float>::quiet_NaN();
    const std::string bad = tmp.file("bad.obj");
    CHECK(stm_aio_write_obj(bad.c_str(), 5, nan_xyz, 1, nullptr, offsets, conn, err,
                            sizeof err) == STM_AIO_ERROR_INVALID_ARGUMENT);
    CHECK(contains(err, "vertex 1"));
    CHECK(stm_aio_write_obj(tmp.file("no/dir/x.obj").c_str(), 5, xyz, 1, nullptr, offsets, conn,
                            err, sizeof err) == STM_AIO_ERROR_IO);
    CHECK(list_dir(tmp.path()) == std::vector<std::string>{"one.obj"});
}

TEST_CASE("Writers refuse what their readers refuse, with a message and no file (issue 19 "
          "row 12)",
          "[anim_io]")
{
    TempDir tmp;
    char err[512];
    const float inf = std::numeric_limits<float>::infinity();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<float> frame = ramp(3 * 4);

    // PC2: the reader refuses a start frame or sample rate that is not finite, so the
    // writer refuses one that is not finite as the float32 the header stores.
    const std::string pc2 = tmp.file("out.pc2");
    struct Case {
        double start, rate;
        const char *what;
    };
    for (const Case &c : {Case{0, nan, "sample rate nan"}, Case{1e300, 1, "start frame 1e+300"},
                          Case{-HUGE_VAL, 1, "start frame -inf"},
                          Case{0, 2.0 * FLT_MAX, "sample rate 6.80565e+38"}}) {
        stm_aio_pc2_writer *w = nullptr;
        CHECK(stm_aio_pc2_writer_open(&w, pc2.c_str(), 4, 1, c.start, c.rate, err, sizeof err) ==
              STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(w == nullptr);
        CHECK(contains(err, c.what));
        CHECK(contains(err, "float32"));
    }
    CHECK(list_dir(tmp.path()).empty());
    // The extremes of float32 are written and read back.
    {
        stm_aio_pc2_writer *w = nullptr;
        REQUIRE(stm_aio_pc2_writer_open(&w, pc2.c_str(), 4, 1, -FLT_MAX, FLT_MAX, err,
                                        sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_write(w, frame.data(), 1, err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_close(w, err, sizeof err) == STM_AIO_OK);
        Reader rd;
        REQUIRE(stm_aio_reader_open(&rd.r, pc2.c_str(), STM_AIO_FORMAT_AUTO, err, sizeof err) ==
                STM_AIO_OK);
        float start = 0, rate = 0;
        stm_aio_reader_pc2_timing(rd.r, &start, &rate);
        CHECK(start == -FLT_MAX);
        CHECK(rate == FLT_MAX);
    }
    // Non-finite coordinates: PC2 (at write), MDD and OBJ (before anything is created).
    {
        std::vector<float> bad = frame;
        bad[5] = -inf;
        stm_aio_pc2_writer *w = nullptr;
        const std::string p2 = tmp.file("bad.pc2");
        REQUIRE(stm_aio_pc2_writer_open(&w, p2.c_str(), 4, 1, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        CHECK(stm_aio_pc2_writer_write(w, bad.data(), 1, err, sizeof err) ==
              STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(contains(err, "frame 0, vertex 1: non-finite z"));
        CHECK(stm_aio_pc2_writer_close(w, err, sizeof err) != STM_AIO_OK);
        CHECK(stm_aio_write_mdd(tmp.file("bad.mdd").c_str(), 4, 1, bad.data(), nullptr, err,
                                sizeof err) == STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(stm_aio_write_obj(tmp.file("bad.obj").c_str(), 4, bad.data(), 0, nullptr, nullptr,
                                nullptr, err, sizeof err) == STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(list_dir(tmp.path()) == std::vector<std::string>{"out.pc2"});
    }

    // OBJ: the reader refuses a face of fewer than 3 points, so the writer does too (for
    // the single file and the directory writer alike).
    const float tri[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t two_off[] = {0, 2};
    const uint32_t two_conn[] = {0, 1};
    for (uint8_t type : {uint8_t(5), uint8_t(7), uint8_t(9)}) {
        CHECK(stm_aio_write_obj(tmp.file("f2.obj").c_str(), 3, tri, 1, &type, two_off, two_conn,
                                err, sizeof err) == STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(contains(err, "cell 0 is a face of 2 points"));
        stm_aio_obj_dir_writer *dw = nullptr;
        CHECK(stm_aio_obj_dir_writer_open(&dw, tmp.file("f2").c_str(), 3, 1, &type, two_off,
                                          two_conn, 0, err, sizeof err) ==
              STM_AIO_ERROR_INVALID_ARGUMENT);
        CHECK(dw == nullptr);
    }
    // ... but a line of 2 points is an 'l' record, which the reader ignores.
    const uint8_t line = 3;
    REQUIRE(stm_aio_write_obj(tmp.file("line.obj").c_str(), 3, tri, 1, &line, two_off, two_conn,
                              err, sizeof err) == STM_AIO_OK);
    Mesh lm;
    REQUIRE(stm_aio_read_obj(tmp.file("line.obj").c_str(), &lm.m, err, sizeof err) == STM_AIO_OK);
    CHECK(lm.m.num_cells == 0);

    // OBJ: the reader refuses a file above STM_AIO_OBJ_MAX_BYTES, so the writer refuses a
    // frame whose text would be larger, and leaves nothing (shown with a small limit).
    const float extremes[] = {FLT_MAX, -FLT_MAX, 1.4e-45f, 0.1f, -0.0f, 3e-38f, 1, 2, 3};
    const uint32_t tri_off[] = {0, 3};
    const uint32_t tri_conn[] = {0, 1, 2};
    const std::string ok = tmp.file("x.obj");
    REQUIRE(stm_aio_write_obj(ok.c_str(), 3, extremes, 1, nullptr, tri_off, tri_conn, err,
                              sizeof err) == STM_AIO_OK);
    const uint64_t size = stmtest::read_file(ok).size();
    Mesh xm;
    REQUIRE(stm_aio_read_obj(ok.c_str(), &xm.m, err, sizeof err) == STM_AIO_OK);
    CHECK(std::memcmp(xm.m.positions, extremes, sizeof extremes) == 0); // bit for bit
    const std::string limited = tmp.file("limited.obj");
    REQUIRE(stm_aio__write_obj_limited(limited.c_str(), size, 3, extremes, 1, nullptr, tri_off,
                                       tri_conn, err, sizeof err) == STM_AIO_OK);
    CHECK(stmtest::read_file(limited) == stmtest::read_file(ok));
    REQUIRE(unlink(limited.c_str()) == 0);
    for (uint64_t limit : {size - 1, uint64_t(4)}) { // in the vertices, in the faces
        CHECK(stm_aio__write_obj_limited(limited.c_str(), limit, 3, extremes, 1, nullptr,
                                         tri_off, tri_conn, err, sizeof err) ==
              STM_AIO_ERROR_UNSUPPORTED);
        CHECK(contains(err, "limited.obj"));
        CHECK_FALSE(exists(limited));
    }
    for (const std::string &name : list_dir(tmp.path()))
        CHECK(name.find("partial") == std::string::npos);
}

TEST_CASE("Writers write through a temporary file of their own: unique, exclusive, synced, "
          "never through a symbolic link (issue 19 rows 7 and 8)",
          "[anim_io]")
{
    TempDir tmp;
    char err[512];
    const uint32_t V = 3;
    std::vector<float> a = ramp(3 * V * 2, 0.5f), b = ramp(3 * V * 2, -0.25f);
    const std::string path = tmp.file("out.pc2");

    SECTION("PC2: two writers of one path never touch each other's temporary file")
    {
        stm_aio_pc2_writer *wa = nullptr, *wb = nullptr;
        REQUIRE(stm_aio_pc2_writer_open(&wa, path.c_str(), V, 2, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_open(&wb, path.c_str(), V, 2, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        const std::string ta = stm_aio_pc2_writer_temporary_path(wa);
        const std::string tb = stm_aio_pc2_writer_temporary_path(wb);
        CHECK(is_temporary_name_of(ta, path));
        CHECK(is_temporary_name_of(tb, path));
        CHECK(ta != tb);
        CHECK(stm_aio_pc2_writer_temporary_path(nullptr) == nullptr);
        // The second one fails and goes: the first one's file is still there and whole.
        REQUIRE(stm_aio_pc2_writer_write(wa, a.data(), 1, err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_write(wb, b.data(), 1, err, sizeof err) == STM_AIO_OK);
        CHECK(stm_aio_pc2_writer_close(wb, err, sizeof err) != STM_AIO_OK); // 1 of 2 frames
        CHECK_FALSE(exists(tb));
        REQUIRE(exists(ta));
        REQUIRE(stm_aio_pc2_writer_write(wa, a.data() + 3 * V, 1, err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_close(wa, err, sizeof err) == STM_AIO_OK);
        CHECK(stmtest::read_file(path).size() == 32 + 12 * V * 2);
        Reader rd;
        REQUIRE(stm_aio_reader_open(&rd.r, path.c_str(), STM_AIO_FORMAT_AUTO, err, sizeof err) ==
                STM_AIO_OK);
        std::vector<float> back(a.size());
        size_t got = 0;
        REQUIRE(stm_aio_reader_read(rd.r, back.data(), 2, &got, err, sizeof err) == STM_AIO_OK);
        CHECK(back == a);
        // Both finishing: the last rename wins, and either file is complete.
        REQUIRE(stm_aio_pc2_writer_open(&wa, path.c_str(), V, 2, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_open(&wb, path.c_str(), V, 2, 0, 1, err, sizeof err) ==
                STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_write(wa, a.data(), 2, err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_write(wb, b.data(), 2, err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_close(wa, err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_pc2_writer_close(wb, err, sizeof err) == STM_AIO_OK);
        Reader rd2;
        REQUIRE(stm_aio_reader_open(&rd2.r, path.c_str(), STM_AIO_FORMAT_AUTO, err, sizeof err) ==
                STM_AIO_OK);
        REQUIRE(stm_aio_reader_read(rd2.r, back.data(), 2, &got, err, sizeof err) == STM_AIO_OK);
        CHECK(back == b);
        CHECK(list_dir(tmp.path()) == std::vector<std::string>{"out.pc2"});
    }
    SECTION("a symbolic link planted at the output path is replaced, its target untouched")
    {
        const std::string victim = tmp.file("victim.txt");
        write_text(victim, "precious\n");
        const uint32_t tri_off[] = {0, 3};
        const uint32_t tri_conn[] = {0, 1, 2};
        for (const char *name : {"link.pc2", "link.mdd", "link.obj"}) {
            const std::string link = tmp.file(name);
            REQUIRE(symlink(victim.c_str(), link.c_str()) == 0);
            if (contains(name, ".pc2")) {
                stm_aio_pc2_writer *w = nullptr;
                REQUIRE(stm_aio_pc2_writer_open(&w, link.c_str(), V, 2, 0, 1, err, sizeof err) ==
                        STM_AIO_OK);
                REQUIRE(stm_aio_pc2_writer_write(w, a.data(), 2, err, sizeof err) == STM_AIO_OK);
                REQUIRE(stm_aio_pc2_writer_close(w, err, sizeof err) == STM_AIO_OK);
            } else if (contains(name, ".mdd")) {
                REQUIRE(stm_aio_write_mdd(link.c_str(), V, 2, a.data(), nullptr, err,
                                          sizeof err) == STM_AIO_OK);
            } else {
                REQUIRE(stm_aio_write_obj(link.c_str(), V, a.data(), 1, nullptr, tri_off,
                                          tri_conn, err, sizeof err) == STM_AIO_OK);
            }
            CHECK_FALSE(is_symlink(link));
            CHECK(stmtest::read_file(link).size() > 20);
            CHECK(stmtest::read_file(victim) == std::vector<unsigned char>{'p', 'r', 'e', 'c', 'i',
                                                                           'o', 'u', 's', '\n'});
        }
        CHECK(list_dir(tmp.path()).size() == 4);
    }
    SECTION("OBJ directories: unique temporary directories, a symbolic link at DIR refused, "
            "and the signal-safe removal")
    {
        const std::string dir = tmp.file("frames");
        stm_aio_obj_dir_writer *wa = nullptr, *wb = nullptr;
        REQUIRE(stm_aio_obj_dir_writer_open(&wa, dir.c_str(), V, 0, nullptr, nullptr, nullptr, 0,
                                            err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_obj_dir_writer_open(&wb, dir.c_str(), V, 0, nullptr, nullptr, nullptr,
                                            98, err, sizeof err) == STM_AIO_OK);
        const std::string ta = stm_aio_obj_dir_writer_temporary_path(wa);
        const std::string tb = stm_aio_obj_dir_writer_temporary_path(wb);
        CHECK(is_temporary_name_of(ta, dir));
        CHECK(is_temporary_name_of(tb, dir));
        CHECK(ta != tb);
        REQUIRE(stm_aio_obj_dir_writer_write(wa, a.data(), 2, err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_obj_dir_writer_write(wb, b.data(), 2, err, sizeof err) == STM_AIO_OK);
        REQUIRE(stm_aio_obj_dir_writer_write(wb, b.data(), 2, err, sizeof err) == STM_AIO_OK);
        std::vector<std::string> names = list_dir(tb);
        std::sort(names.begin(), names.end());
        CHECK(names == std::vector<std::string>{"frame_00098.obj", "frame_00099.obj",
                                                "frame_00100.obj", "frame_00101.obj"});
        // What a signal handler calls: every frame file and the directory go, the
        // writer is left as it was (abort then finds nothing to remove).
        stm_aio_obj_dir_writer_remove_temporary(wb);
        CHECK_FALSE(exists(tb));
        stm_aio_obj_dir_writer_abort(wb);
        stm_aio_obj_dir_writer_remove_temporary(nullptr);
        REQUIRE(exists(ta));
        REQUIRE(stm_aio_obj_dir_writer_close(wa, err, sizeof err) == STM_AIO_OK);
        CHECK(list_dir(dir).size() == 2);
        CHECK(list_dir(tmp.path()) == std::vector<std::string>{"frames"});

        const std::string target = tmp.file("target"), link = tmp.file("linked");
        REQUIRE(mkdir(target.c_str(), 0777) == 0);
        REQUIRE(symlink(target.c_str(), link.c_str()) == 0);
        CHECK(stm_aio_obj_dir_writer_open(&wa, link.c_str(), V, 0, nullptr, nullptr, nullptr, 0,
                                          err, sizeof err) == STM_AIO_ERROR_IO);
        CHECK(contains(err, "is a symbolic link"));
        CHECK(list_dir(target).empty());
    }
    SECTION("a PC2 or MDD path that is a directory is refused before anything is written")
    {
        const std::string d = tmp.file("adir.pc2");
        REQUIRE(mkdir(d.c_str(), 0777) == 0);
        stm_aio_pc2_writer *w = nullptr;
        CHECK(stm_aio_pc2_writer_open(&w, d.c_str(), V, 2, 0, 1, err, sizeof err) ==
              STM_AIO_ERROR_IO);
        CHECK(contains(err, "is a directory"));
        CHECK(stm_aio_write_mdd(d.c_str(), V, 2, a.data(), nullptr, err, sizeof err) ==
              STM_AIO_ERROR_IO);
        CHECK(list_dir(tmp.path()) == std::vector<std::string>{"adir.pc2"});
    }
}

TEST_CASE("Status strings exist for every status", "[anim_io]")
{
    for (int s = 0; s <= 6; ++s)
        CHECK(std::strlen(stm_aio_status_string(static_cast<stm_aio_status>(s))) > 0);
    CHECK(std::string(stm_aio_status_string(static_cast<stm_aio_status>(99))) ==
          "unknown status");
}
