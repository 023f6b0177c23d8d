// Robustness of the library against hostile input and faults (docs/robustness.md):
// allocation limits, allocation failure and write failure at every point of an encode
// and a decode, corruption and truncation of every byte, bad encoder input.
#include "stm.h"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <sys/resource.h>
#include <vector>

using namespace stmtest;

namespace {

// Counts allocations, live blocks and bytes, the largest block and the peak; fails
// the fail_at-th allocation (1-based; 0 = none).  Blocks carry their size in front.
struct CountingAllocator {
    long allocations = 0, live = 0, fail_at = 0, failed = 0;
    size_t live_bytes = 0, peak_bytes = 0, largest = 0;
    stm_allocator hooks;

    CountingAllocator()
    {
        hooks.opaque = this;
        hooks.alloc = [](void *o, size_t n) -> void * {
            auto *c = static_cast<CountingAllocator *>(o);
            c->allocations++;
            if (c->fail_at && c->allocations == c->fail_at) {
                c->failed++;
                return nullptr;
            }
            if (n > std::numeric_limits<size_t>::max() - 16)
                return nullptr;
            auto *p = static_cast<unsigned char *>(std::malloc(n + 16));
            if (!p)
                return nullptr;
            std::memcpy(p, &n, sizeof(n));
            c->live++;
            c->live_bytes += n;
            c->largest = std::max(c->largest, n);
            c->peak_bytes = std::max(c->peak_bytes, c->live_bytes);
            return p + 16;
        };
        hooks.free = [](void *o, void *p) {
            if (!p)
                return;
            auto *c = static_cast<CountingAllocator *>(o);
            auto *base = static_cast<unsigned char *>(p) - 16;
            size_t n;
            std::memcpy(&n, base, sizeof(n));
            c->live--;
            c->live_bytes -= n;
            std::free(base);
        };
    }
};

// What the decoder may allocate for a stream of `size` bytes (docs/robustness.md, the
// same rule as fuzz/fuzz_common.h): a declared size is believed up to 1032:1 (zlib's
// largest expansion; the connectivity coder's 1024:1), and the connectivity's working
// arrays take a fixed multiple of what it declares (the coder's edge lists 8 bytes
// per byte of point ids, the trajectory codec's traversal about 20 at its peak).
size_t largest_allowed(size_t size)
{
    return 8 * (1032 * size + 1024) + (64 << 10);
}
size_t peak_allowed(size_t size)
{
    return 32 * (1032 * size + 1024) + (256 << 10);
}
// For streams that went through a byte flip or a cut: every size the decoder trusts
// is behind a CRC, so nothing much beyond the bytes present is ever allocated.
size_t tight_largest_allowed(size_t size)
{
    return 4 * size + (64 << 10);
}

struct Decoded {
    stm_status open = STM_OK, read = STM_OK;
    uint64_t frames = 0;
    int truncated = 0;
    std::vector<float> xyz;
    std::string detail;
};

// Opens `bytes` and reads every frame and segment fact through `alloc`.  Frees the
// decoder before returning.
Decoded decode_with(const std::vector<uint8_t> &bytes, size_t size, CountingAllocator &alloc)
{
    Decoded d;
    stm_decoder *dec = nullptr;
    stm_status st = stm_decoder_create(&dec, &alloc.hooks);
    if (st != STM_OK) {
        d.open = st;
        d.detail = "create failed";
        return d;
    }
    d.open = stm_decoder_open_memory(dec, bytes.data(), size);
    d.detail = stm_decoder_error_detail(dec);
    if (d.open == STM_OK) {
        d.frames = stm_decoder_num_frames(dec);
        d.truncated = stm_decoder_is_truncated(dec);
        d.xyz.resize(d.frames * 3 * stm_decoder_num_vertices(dec));
        if (d.frames)
            d.read = stm_decoder_read_frames(dec, 0, d.frames, d.xyz.data());
        for (uint32_t s = 0; d.read == STM_OK && s < stm_decoder_num_segments(dec); s++)
            d.read = stm_decoder_segment_info(dec, s, nullptr, nullptr, nullptr, nullptr,
                                              nullptr, nullptr);
        d.detail = stm_decoder_error_detail(dec);
    }
    stm_decoder_free(dec);
    return d;
}

struct Stream {
    Animation a;
    std::vector<uint8_t> bytes;
    std::vector<float> all;
    std::vector<uint64_t> segment_end;   // byte offset where each SEGM chunk ends
    std::vector<uint64_t> segment_first; // its first frame
};


// Fills the segment layout of s.bytes (and s.all, the frame count and vertex count).
void describe(Stream &s)
{
    s.all = decode_all(s.bytes);
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, s.bytes.data(), s.bytes.size()) == STM_OK);
    s.a.num_vertices = stm_decoder_num_vertices(dec);
    s.a.num_frames = stm_decoder_num_frames(dec);
    const uint32_t header = s.bytes[12] | (s.bytes[13] << 8);
    uint64_t end = header + stm_decoder_connectivity_bytes(dec);
    for (uint32_t i = 0; i < stm_decoder_num_segments(dec); i++) {
        uint64_t first, bytes;
        REQUIRE(stm_decoder_segment_info(dec, i, &first, nullptr, &bytes, nullptr, nullptr,
                                         nullptr) == STM_OK);
        end += bytes;
        s.segment_end.push_back(end);
        s.segment_first.push_back(first);
    }
    stm_decoder_free(dec);
}

// The wave encoded in blocks of 8 frames (one vertex group), by quant_bits:
// 0: codec 1 (float32, the default of encode()); 8..24: codec 2 (quantized);
// 3: codec 3 at KG 2 %; 4: codec 3 in the error-bounded mode (with a correction
// block); 1: the golden file of segments of two vertex groups, written by hand
// (tests/make_test_files.c), so that labels and group payloads are damaged too.
Stream make_stream(uint32_t quant_bits)
{
    Stream s;
    if (quant_bits == 1) {
        s.bytes = read_file(std::string(STM_TEST_DATA_DIR) + "/good-two-groups.stm");
    } else if (quant_bits == 3 || quant_bits == 4) {
        s.a = make_wave(6, 5, 30);
        s.bytes = encode(s.a, {{STM_PARAM_CODEC, 3},
                               {STM_PARAM_MODE, 0},
                               {STM_PARAM_BLOCK_FRAMES, 8},
                               {STM_PARAM_TARGET_KG, 2},
                               {STM_PARAM_MAX_ERROR_REL, quant_bits == 4 ? 1e-3 : 0}});
    } else {
        s.a = make_wave(6, 5, 30);
        s.bytes = encode(s.a, {{STM_PARAM_MODE, 0},
                               {STM_PARAM_BLOCK_FRAMES, 8},
                               {STM_PARAM_QUANT_BITS, (double)quant_bits}});
    }
    describe(s);
    return s;
}

bool file_exists(const std::string &path)
{
    FILE *f = std::fopen(path.c_str(), "rb");
    if (f)
        std::fclose(f);
    return f != nullptr;
}

}  // namespace

// ---------------------------------------------------------------------------------
// 3. Allocation limits
// ---------------------------------------------------------------------------------

TEST_CASE("absurd sizes are corrupt before anything large is allocated", "[robustness][limits]")
{
    const char *files[] = {"bad-header-2e31-vertices.stm", "bad-header-2e31-cells.stm",
                           "bad-index-2e40-frames.stm", "bad-index-2e30-segments.stm",
                           "bad-connectivity-longer-than-file.stm"};
    for (const char *name : files) {
        INFO(name);
        std::vector<uint8_t> bytes = read_file(std::string(STM_TEST_DATA_DIR) + "/" + name);
        CountingAllocator alloc;
        Decoded d = decode_with(bytes, bytes.size(), alloc);
        INFO(d.detail << "; largest allocation " << alloc.largest);
        REQUIRE(d.open == STM_ERROR_CORRUPT);
        REQUIRE(!d.detail.empty());
        REQUIRE(alloc.largest <= tight_largest_allowed(bytes.size()));
        REQUIRE(alloc.live == 0);
    }
    // A segment claiming 2^31 frames: the index opens, the segment is refused.
    std::vector<uint8_t> bytes =
        read_file(std::string(STM_TEST_DATA_DIR) + "/bad-segment-2e31-frames.stm");
    CountingAllocator alloc;
    Decoded d = decode_with(bytes, bytes.size(), alloc);
    REQUIRE(d.open == STM_OK);
    REQUIRE(d.read == STM_ERROR_CORRUPT);
    REQUIRE(alloc.largest <= tight_largest_allowed(bytes.size()));
    REQUIRE(alloc.live == 0);
}

TEST_CASE("the decoder's memory is bounded by the stream's size", "[robustness][limits]")
{
    // Every golden file and fuzz seed, whole.
    std::vector<std::string> paths;
    std::ifstream manifest(std::string(STM_TEST_DATA_DIR) + "/expected.txt");
    std::string line;
    while (std::getline(manifest, line))
        if (!line.empty() && line[0] != '#')
            paths.push_back(std::string(STM_TEST_DATA_DIR) + "/" +
                            line.substr(0, line.find(' ')));
    REQUIRE(paths.size() >= 20);
    for (const std::string &p : paths) {
        INFO(p);
        std::vector<uint8_t> bytes = read_file(p);
        CountingAllocator alloc;
        decode_with(bytes, bytes.size(), alloc);
        INFO("largest " << alloc.largest << ", peak " << alloc.peak_bytes);
        REQUIRE(alloc.largest <= largest_allowed(bytes.size()));
        REQUIRE(alloc.peak_bytes <= peak_allowed(bytes.size()));
        REQUIRE(alloc.live == 0);
    }
}

// ---------------------------------------------------------------------------------
// 4. Fault injection
// ---------------------------------------------------------------------------------

namespace {

// Runs a whole encode (create .. free) with `alloc`, to memory or to `path`.
// Returns the first failing status (STM_OK if none).
// quant_bits 0 or 8..24: the paper's codec 1 or 2; 3: codec 3; 4: codec 3 with an
// error bound.
stm_status encode_with(const Animation &a, uint32_t quant_bits, CountingAllocator &alloc,
                       const char *path, std::vector<uint8_t> *out, std::string *detail)
{
    stm_encoder *enc = nullptr;
    stm_status st = stm_encoder_create(&enc, &alloc.hooks);
    if (st != STM_OK) {
        REQUIRE(enc == nullptr);
        *detail = "create failed";
        return st;
    }
    st = stm_encoder_set_param(enc, STM_PARAM_MODE, 0);
    if (st == STM_OK)
        st = stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, 8);
    if (st == STM_OK)
        st = stm_encoder_set_param(enc, STM_PARAM_CODEC, quant_bits >= 3 && quant_bits <= 4 ? 3 : 1);
    if (st == STM_OK && quant_bits == 4)
        st = stm_encoder_set_param(enc, STM_PARAM_MAX_ERROR_REL, 1e-3);
    if (st == STM_OK && (quant_bits < 3 || quant_bits > 4))
        st = stm_encoder_set_param(enc, STM_PARAM_QUANT_BITS, quant_bits);
    if (st == STM_OK)
        st = stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(),
                                  a.cell_types.data(), a.cell_offsets.data(),
                                  a.connectivity.data());
    if (st == STM_OK)
        st = path ? stm_encoder_open_file(enc, path)
                  : stm_encoder_open_callback(enc, append_bytes, out);
    for (uint64_t f = 0; st == STM_OK && f < a.num_frames; f += 7)
        st = stm_encoder_push_frames(enc, a.frame(f),
                                     (size_t)std::min<uint64_t>(7, a.num_frames - f), nullptr);
    if (st == STM_OK)
        st = stm_encoder_finish(enc);
    *detail = stm_encoder_error_detail(enc);
    stm_encoder_free(enc);
    return st;
}

}  // namespace

TEST_CASE("every failed allocation of an encode gives out of memory and leaks nothing",
          "[robustness][oom]")
{
    const Animation a = make_wave(6, 5, 30);
    const std::string path = "test_robustness_oom.stm";
    int tried = 0;
    for (uint32_t quant : {0u, 12u, 3u, 4u})
        for (int to_file = 0; to_file < 2; to_file++) {
            CountingAllocator count;
            std::vector<uint8_t> out;
            std::string detail;
            REQUIRE(encode_with(a, quant, count, to_file ? path.c_str() : nullptr, &out,
                                &detail) == STM_OK);
            REQUIRE(count.live == 0);
            std::remove(path.c_str());
            REQUIRE(count.allocations > 10);
            for (long n = 1; n <= count.allocations; n++) {
                CountingAllocator alloc;
                alloc.fail_at = n;
                out.clear();
                stm_status st = encode_with(a, quant, alloc, to_file ? path.c_str() : nullptr,
                                            &out, &detail);
                INFO("quant " << quant << (to_file ? ", to a file" : ", to a callback")
                              << ": allocation " << n << " of " << count.allocations
                              << " fails: " << stm_status_string(st) << ": " << detail);
                REQUIRE(alloc.failed == 1);
                REQUIRE(st == STM_ERROR_OUT_OF_MEMORY);
                REQUIRE(!detail.empty());
                REQUIRE(alloc.live == 0);
                REQUIRE(alloc.live_bytes == 0);
                if (to_file) {
                    REQUIRE(!file_exists(path));
                    REQUIRE(stmtest::partial_files(path).empty());
                }
                tried++;
            }
        }
    WARN(tried << " allocation failures injected");
    REQUIRE(tried > 40);
}

TEST_CASE("every failed allocation of a decode gives out of memory and leaks nothing",
          "[robustness][oom]")
{
    int tried = 0;
    for (uint32_t quant : {0u, 12u, 1u, 3u, 4u})
        for (int cut = 0; cut < 2; cut++) {
            Stream s = make_stream(quant);
            // Whole (through the index), or cut inside segment 3 (the scan).
            REQUIRE(!s.segment_end.empty());
            const size_t size =
                cut ? (size_t)s.segment_end[std::min<size_t>(2, s.segment_end.size() - 1)] - 10
                    : s.bytes.size();
            CountingAllocator count;
            Decoded whole = decode_with(s.bytes, size, count);
            REQUIRE(whole.open == STM_OK);
            REQUIRE(whole.read == STM_OK);
            REQUIRE(whole.truncated == cut);
            for (long n = 1; n <= count.allocations; n++) {
                CountingAllocator alloc;
                alloc.fail_at = n;
                Decoded d = decode_with(s.bytes, size, alloc);
                stm_status st = d.open != STM_OK ? d.open : d.read;
                INFO("quant " << quant << (cut ? ", cut" : "") << ": allocation " << n
                              << " of " << count.allocations << " fails: "
                              << stm_status_string(st) << ": " << d.detail);
                REQUIRE(alloc.failed == 1);
                REQUIRE(st == STM_ERROR_OUT_OF_MEMORY);
                REQUIRE(!d.detail.empty());
                REQUIRE(alloc.live == 0);
                tried++;
            }
        }
    WARN(tried << " allocation failures injected");
    REQUIRE(tried > 20);
}

TEST_CASE("a write callback failing at any call gives an IO error and no complete stream",
          "[robustness][io]")
{
    const Animation a = make_wave(6, 5, 30);
    struct Sink {
        long calls = 0, fail_at = -1;
        std::vector<uint8_t> bytes;
    };
    auto write = [](void *o, const void *data, size_t size) -> int {
        auto *s = static_cast<Sink *>(o);
        if (s->calls++ == s->fail_at)
            return 1;
        s->bytes.insert(s->bytes.end(), (const uint8_t *)data, (const uint8_t *)data + size);
        return 0;
    };
    auto run = [&](Sink &sink, CountingAllocator &alloc, std::string &detail,
                   uint64_t &written) {
        stm_encoder *enc;
        REQUIRE(stm_encoder_create(&enc, &alloc.hooks) == STM_OK);
        REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 0) == STM_OK);
        REQUIRE(stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, 8) == STM_OK);
        REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(),
                                     a.cell_types.data(), a.cell_offsets.data(),
                                     a.connectivity.data()) == STM_OK);
        stm_status st = stm_encoder_open_callback(enc, write, &sink);
        for (uint64_t f = 0; st == STM_OK && f < a.num_frames; f += 5)
            st = stm_encoder_push_frames(enc, a.frame(f), 5, nullptr);
        if (st == STM_OK)
            st = stm_encoder_finish(enc);
        detail = stm_encoder_error_detail(enc);
        written = stm_encoder_bytes_written(enc);
        // A failed encoder stays failed.
        if (st != STM_OK)
            REQUIRE(stm_encoder_finish(enc) == STM_ERROR_BAD_STATE);
        stm_encoder_free(enc);
        return st;
    };
    Sink all;
    CountingAllocator count;
    std::string detail;
    uint64_t written;
    REQUIRE(run(all, count, detail, written) == STM_OK);
    REQUIRE(all.calls > 5);
    for (long k = 0; k < all.calls; k++) {
        Sink sink;
        sink.fail_at = k;
        CountingAllocator alloc;
        stm_status st = run(sink, alloc, detail, written);
        INFO("write call " << k << " of " << all.calls << " fails: " << detail);
        REQUIRE(st == STM_ERROR_IO);
        REQUIRE(detail.find("callback") != std::string::npos);
        REQUIRE(written == sink.bytes.size());
        REQUIRE(alloc.live == 0);
        // What reached the output never looks complete: no trailer, so either it does
        // not open or it opens as cut short, with the frames it really holds.
        CountingAllocator dalloc;
        Decoded d = decode_with(sink.bytes, sink.bytes.size(), dalloc);
        if (d.open == STM_OK) {
            REQUIRE(d.truncated == 1);
            REQUIRE(d.read == STM_OK);
            REQUIRE(d.frames <= a.num_frames);
        }
    }
}

TEST_CASE("a file write failing at any point leaves neither the file nor a partial file",
          "[robustness][io]")
{
    // Big enough that stdio flushes in the middle of the stream, not only at the end.
    const Animation a = make_wave(40, 30, 50);
    const std::string path = "test_robustness_fsize.stm";
    std::remove(path.c_str());
    CountingAllocator count;
    std::string detail;
    std::vector<uint8_t> unused;
    REQUIRE(encode_with(a, 0, count, path.c_str(), &unused, &detail) == STM_OK);
    const size_t size = read_file(path).size();
    std::remove(path.c_str());
    REQUIRE(size > 3 * BUFSIZ);

    // RLIMIT_FSIZE makes every write past the limit fail with EFBIG (SIGXFSZ ignored).
    struct rlimit saved;
    REQUIRE(getrlimit(RLIMIT_FSIZE, &saved) == 0);
    void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
    int tried = 0;
    std::vector<size_t> limits = {0, 1, 47, 48, 100, size - 17, size - 16, size - 1};
    for (size_t l = 4096; l < size; l += size / 37)
        limits.push_back(l);
    for (size_t limit : limits) {
        struct rlimit lim = saved;
        lim.rlim_cur = limit;
        REQUIRE(setrlimit(RLIMIT_FSIZE, &lim) == 0);
        CountingAllocator alloc;
        stm_status st = encode_with(a, 0, alloc, path.c_str(), &unused, &detail);
        REQUIRE(setrlimit(RLIMIT_FSIZE, &saved) == 0);
        INFO("file size limit " << limit << " of " << size << ": " << detail);
        REQUIRE(st == STM_ERROR_IO);
        REQUIRE(!detail.empty());
        REQUIRE(!file_exists(path));
        REQUIRE(stmtest::partial_files(path).empty());
        REQUIRE(alloc.live == 0);
        tried++;
    }
    std::signal(SIGXFSZ, old_handler);
    WARN(tried << " file size limits for a file of " << size << " bytes");
    REQUIRE(tried > 30);
}

// ---------------------------------------------------------------------------------
// 5. Corruption and truncation
// ---------------------------------------------------------------------------------

TEST_CASE("a cut at any byte recovers exactly the segments completed before it",
          "[robustness][container]")
{
    long tried = 0;
    for (uint32_t quant : {0u, 16u, 1u, 3u, 4u}) {
        Stream s = make_stream(quant);
        const size_t frame = 3 * s.a.num_vertices;
        // The last segment chunk ends before the index and the trailer, so some cuts
        // recover every frame from the segment chunks alone.
        REQUIRE(s.segment_end.back() < s.bytes.size());
        long all_without_index = 0;
        for (size_t cut = 0; cut <= s.bytes.size(); cut++) {
            CountingAllocator alloc;
            Decoded d = decode_with(s.bytes, cut, alloc);
            INFO("quant " << quant << ", cut at " << cut << " of " << s.bytes.size() << ": "
                          << d.detail);
            REQUIRE(alloc.live == 0);
            REQUIRE(alloc.largest <= tight_largest_allowed(cut));
            // Frames of every segment whose chunk ends at or before the cut.
            uint64_t expect = 0;
            for (size_t i = 0; i < s.segment_end.size(); i++)
                if (s.segment_end[i] <= cut)
                    expect = i + 1 < s.segment_first.size() ? s.segment_first[i + 1]
                                                            : s.a.num_frames;
            if (d.open != STM_OK) {
                REQUIRE((d.open == STM_ERROR_TRUNCATED || d.open == STM_ERROR_CORRUPT));
                REQUIRE(cut < s.segment_end[0]);
                REQUIRE(!d.detail.empty());
            } else {
                REQUIRE(d.truncated == (cut < s.bytes.size() ? 1 : 0));
                REQUIRE(d.frames == expect);
                REQUIRE(d.read == STM_OK);
                REQUIRE(std::equal(d.xyz.begin(), d.xyz.end(), s.all.begin()));
                REQUIRE(d.xyz.size() == expect * frame);
                if (d.truncated && d.frames == s.a.num_frames)
                    all_without_index++;
            }
            tried++;
        }
        INFO("quant " << quant);
        REQUIRE(all_without_index == (long)(s.bytes.size() - s.segment_end.back()));
    }
    WARN(tried << " cuts");
    REQUIRE(tried > 1000);
}

TEST_CASE("every single-byte change of every pattern is harmless or reported",
          "[robustness][container]")
{
    long tried = 0, reported = 0, harmless = 0;
    for (uint32_t quant : {0u, 16u, 1u, 3u, 4u}) {
        Stream s = make_stream(quant);
        for (size_t i = 0; i < s.bytes.size(); i++)
            for (uint8_t pattern : {0x01, 0x5A, 0x80, 0xFF}) {
                std::vector<uint8_t> bad = s.bytes;
                bad[i] ^= pattern;
                CountingAllocator alloc;
                Decoded d = decode_with(bad, bad.size(), alloc);
                INFO("quant " << quant << ", byte " << i << " ^ " << int(pattern) << ": "
                              << d.detail);
                REQUIRE(alloc.live == 0);
                REQUIRE(alloc.largest <= tight_largest_allowed(bad.size()));
                if (d.open != STM_OK) {
                    REQUIRE((d.open == STM_ERROR_CORRUPT || d.open == STM_ERROR_UNSUPPORTED ||
                             d.open == STM_ERROR_TRUNCATED));
                    REQUIRE(!d.detail.empty());
                    reported++;
                } else if (d.read != STM_OK) {
                    // Once a stream is open, damage found while reading is corruption.
                    REQUIRE(d.read == STM_ERROR_CORRUPT);
                    REQUIRE(!d.detail.empty());
                    reported++;
                } else {
                    // Decoded frames are exactly the original ones (a damaged trailer
                    // may turn the stream into a cut one, with fewer frames).
                    REQUIRE(d.frames <= s.a.num_frames);
                    REQUIRE(std::equal(d.xyz.begin(), d.xyz.end(), s.all.begin()));
                    harmless++;
                }
                tried++;
            }
    }
    WARN(tried << " changes: " << reported << " reported, " << harmless << " harmless");
    REQUIRE(tried > 10000);
    REQUIRE(reported > tried / 2);
}

// ---------------------------------------------------------------------------------
// 6. Bad encoder input: each case encodes correctly or fails with
//    STM_ERROR_INVALID_ARGUMENT and a detail message.
// ---------------------------------------------------------------------------------

namespace {

struct Case {
    std::string name;
    Animation a;
    bool must_fail = false;
    double omega = 0.999;
};

// Encodes `c` (mode 0) and, on success, checks the round trip against the KG bound
// 100 sqrt(1 - omega) (or, when the animation has no deviation from its centroid, a
// maximum error of float rounding).  Returns the status and the detail.
std::pair<stm_status, std::string> try_encode(const Case &c)
{
    const Animation &a = c.a;
    stm_encoder *enc;
    std::vector<uint8_t> out;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 0) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_OMEGA, c.omega) == STM_OK);
    stm_status st = stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(),
                                         a.cell_types.empty() ? nullptr : a.cell_types.data(),
                                         a.cell_offsets.data(),
                                         a.connectivity.empty() ? nullptr
                                                                : a.connectivity.data());
    if (st == STM_OK)
        st = stm_encoder_open_callback(enc, append_bytes, &out);
    for (uint64_t f = 0; st == STM_OK && f < a.num_frames; f += 4)
        st = stm_encoder_push_frames(enc, a.frame(f),
                                     (size_t)std::min<uint64_t>(4, a.num_frames - f), nullptr);
    if (st == STM_OK)
        st = stm_encoder_finish(enc);
    std::string detail = stm_encoder_error_detail(enc);
    stm_encoder_free(enc);
    if (st != STM_OK)
        return {st, detail};
    std::vector<float> back = decode_all(out);
    REQUIRE(back.size() == a.xyz.size());
    double err2 = 0, dev2 = 0, amax = 0;
    for (uint64_t f = 0; f < a.num_frames; f++) {
        double centre[3] = {0, 0, 0};
        for (uint32_t v = 0; v < a.num_vertices; v++)
            for (int k = 0; k < 3; k++)
                centre[k] += a.frame(f)[3 * v + k] / (double)a.num_vertices;
        for (size_t i = 0; i < 3 * (size_t)a.num_vertices; i++) {
            const size_t j = f * 3 * a.num_vertices + i;
            REQUIRE(std::isfinite(back[j]));
            err2 += (back[j] - (double)a.xyz[j]) * (back[j] - (double)a.xyz[j]);
            dev2 += (a.xyz[j] - centre[i % 3]) * (a.xyz[j] - centre[i % 3]);
            amax = std::max(amax, std::fabs((double)a.xyz[j]));
        }
    }
    const double slack = 1e-5 * (amax + 1) * std::sqrt((double)a.xyz.size());
    INFO(c.name << ": |A - A'| = " << std::sqrt(err2) << ", bound "
                << std::sqrt(1 - c.omega) * std::sqrt(dev2) << " + " << slack);
    REQUIRE(std::sqrt(err2) <= std::sqrt(1 - c.omega) * std::sqrt(dev2) + slack);
    return {st, detail};
}

Animation with_extra_vertices(Animation a, uint32_t extra)
{
    Animation b = a;
    b.num_vertices = a.num_vertices + extra;
    b.xyz.clear();
    for (uint64_t f = 0; f < a.num_frames; f++) {
        b.xyz.insert(b.xyz.end(), a.frame(f), a.frame(f) + 3 * a.num_vertices);
        for (uint32_t e = 0; e < extra; e++) {
            b.xyz.push_back(2.0f + e);
            b.xyz.push_back(-1.0f + 0.01f * f);
            b.xyz.push_back(0.5f * e);
        }
    }
    return b;
}

}  // namespace

TEST_CASE("bad encoder input encodes correctly or is an invalid argument",
          "[robustness][input]")
{
    std::vector<Case> cases;
    const Animation wave = make_wave(6, 5, 12);
    auto add = [&](const std::string &name, Animation a, bool must_fail) {
        Case c;
        c.name = name;
        c.a = std::move(a);
        c.must_fail = must_fail;
        cases.push_back(c);
    };
    {
        Animation a = wave;
        a.xyz[3 * a.num_vertices * 5 + 7] = NAN;
        add("a NaN coordinate", a, true);
        a.xyz[3 * a.num_vertices * 5 + 7] = INFINITY;
        add("an infinite coordinate", a, true);
        a.xyz[3 * a.num_vertices * 5 + 7] = -INFINITY;
        add("a negative infinite coordinate", a, true);
    }
    {
        Animation a = wave;
        a.connectivity[4] = a.num_vertices;
        add("a cell index equal to the vertex count", a, true);
        a.connectivity[4] = UINT32_MAX;
        add("a cell index of 2^32-1", a, true);
    }
    {
        Animation a;
        a.num_vertices = 0;
        a.num_frames = 3;
        add("zero vertices", a, true);
        a.num_vertices = (1u << 30) + 1;
        a.num_frames = 0;
        add("more than 2^30 vertices", a, true);
    }
    {
        Animation a;
        a.num_vertices = 1;
        a.num_frames = 10;
        for (int f = 0; f < 10; f++)
            a.xyz.insert(a.xyz.end(), {0.1f * f, 1.0f, -2.0f * f});
        add("one vertex, no cell", a, false);
        a.cell_types = {STM_CELL_VERTEX};
        a.cell_offsets = {0, 1};
        a.connectivity = {0};
        add("one vertex in a vertex cell", a, false);
    }
    {
        Animation a = make_wave(6, 5, 1);
        add("one frame", a, false);
        add("fewer frames than w (3 < 5)", make_wave(6, 5, 3), false);
        add("as many frames as w (5)", make_wave(6, 5, 5), false);
    }
    add("isolated vertices", with_extra_vertices(wave, 4), false);
    {
        // Two copies of the wave side by side, sharing no vertex.
        Animation a = wave, b = wave;
        Animation two = a;
        two.num_vertices = 2 * a.num_vertices;
        two.xyz.clear();
        for (uint64_t f = 0; f < a.num_frames; f++) {
            two.xyz.insert(two.xyz.end(), a.frame(f), a.frame(f) + 3 * a.num_vertices);
            for (uint32_t v = 0; v < b.num_vertices; v++) {
                two.xyz.push_back(b.frame(f)[3 * v] + 3.0f);
                two.xyz.push_back(b.frame(f)[3 * v + 1]);
                two.xyz.push_back(-b.frame(f)[3 * v + 2]);
            }
        }
        for (size_t i = 0; i < b.connectivity.size(); i++)
            two.connectivity.push_back(b.connectivity[i] + a.num_vertices);
        for (size_t c = 0; c < b.cell_types.size(); c++) {
            two.cell_types.push_back(b.cell_types[c]);
            two.cell_offsets.push_back(two.cell_offsets.back() + 3);
        }
        add("two components", two, false);
    }
    {
        Animation a = wave;
        a.connectivity[1] = a.connectivity[0];            // (v, v, w)
        a.connectivity[3] = a.connectivity[4] = a.connectivity[5]; // (u, u, u)
        add("degenerate triangles", a, false);
    }
    {
        // Every vertex doubled: vertex v + V sits exactly where vertex v is.
        Animation a = wave;
        Animation d = a;
        d.num_vertices = 2 * a.num_vertices;
        d.xyz.clear();
        for (uint64_t f = 0; f < a.num_frames; f++)
            for (int copy = 0; copy < 2; copy++)
                d.xyz.insert(d.xyz.end(), a.frame(f), a.frame(f) + 3 * a.num_vertices);
        add("duplicated vertices", d, false);
    }
    {
        Animation a = wave;
        for (uint64_t f = 1; f < a.num_frames; f++)
            std::copy(a.frame(0), a.frame(0) + 3 * a.num_vertices,
                      a.xyz.begin() + f * 3 * a.num_vertices);
        add("a mesh that does not move", a, false);
        std::fill(a.xyz.begin(), a.xyz.end(), 0.25f);
        add("every vertex at the same point", a, false);
    }
    {
        Animation a = wave;
        for (float &x : a.xyz)
            x *= 1e6f;
        add("coordinates of a million", a, false);
    }
    int failed = 0, encoded = 0;
    for (const Case &c : cases) {
        INFO(c.name);
        std::pair<stm_status, std::string> r = try_encode(c);
        INFO(stm_status_string(r.first) << ": " << r.second);
        if (c.must_fail) {
            REQUIRE(r.first == STM_ERROR_INVALID_ARGUMENT);
            REQUIRE(!r.second.empty());
            failed++;
        } else {
            REQUIRE(r.first == STM_OK);
            encoded++;
        }
    }
    REQUIRE(failed == 7);
    REQUIRE(encoded >= 12);
}

TEST_CASE("a NULL batch and an empty batch are handled", "[robustness][input]")
{
    const uint32_t tri[3] = {0, 1, 2};
    const float frame[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    stm_encoder *enc;
    std::vector<uint8_t> out;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 0) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_CODEC, 1) == STM_OK); // exact for one frame
    REQUIRE(stm_encoder_set_triangles(enc, 3, 1, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)) != "");
    REQUIRE(stm_encoder_set_triangles(enc, 3, 1, tri) == STM_OK);
    REQUIRE(stm_encoder_open_callback(enc, append_bytes, &out) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, nullptr, 1, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)) != "");
    REQUIRE(stm_encoder_push_frames(enc, nullptr, 0, nullptr) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, frame, 1, nullptr) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    stm_encoder_free(enc);
    REQUIRE(decode_all(out) == std::vector<float>(frame, frame + 9));
}
