// CONN encoding 4 (conn_order.h, docs/connectivity.md "Encoding 4"): exact round trips
// of the shared meshes in their own order and shuffled (vertex ids, cell order,
// rotations), of synthetic meshes (one triangle, components, non-manifold edges, unused
// vertices, degenerate triangles, a grid), bits per triangle below encoding 2's, and
// decoding of truncated, bit-flipped and random streams.
extern "C" {
#include "coding/conn_codec.h"
#include "coding/conn_order.h"
#include "coding/conn_traversal.h"
}

#include "cell_list.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <random>
#include <string>
#include <vector>

// The encoding 4 stream of make_wave(9, 7) shuffled with seed 6 (the last test).
#define PINNED_WAVE_9_7                                                                    \
    "00240000000000000022bd7eb9e13449714fa8e945b1eaac118dda4ce636133f4f37e71ffe74d009313fa76" \
    "7145b16bce34a8090aa8345e7a0c5f193b1bb7fd924fe6027a32456da2deef6f92c34fc2f3e2b3725f05d4" \
    "55ad1b9d7a0031a80e686cece2ec87a62b90232c55259f14fe86392f1e9bc9f8f3c34bfe8c84a9ec9a89ba" \
    "7f23bec206c5b316cba512e5713d7c8da76833b90d2b9c1191dcf96ad48de3b76d4aecb047a9cf0543d135" \
    "f1a9c5a8de97a516263b49921137c814b10a01cc30611120dca3ef9f97ecdcf7a83100f516142c75e965ec" \
    "8378f0cd72090b66486834c645f6a1ca0f759a1bd890964"

namespace {

using OMesh = stmtest::CellList;

OMesh from_animation(const stmtest::Animation &a) { return stmtest::cells_of(a); }

// Random vertex ids, cell order and rotations (the prototype's leak test).
OMesh shuffled(const OMesh &m, unsigned seed)
{
    std::mt19937 rng(seed);
    std::vector<uint32_t> perm(m.num_vertices), order(m.types.size());
    std::iota(perm.begin(), perm.end(), 0u);
    std::iota(order.begin(), order.end(), 0u);
    std::shuffle(perm.begin(), perm.end(), rng);
    std::shuffle(order.begin(), order.end(), rng);
    OMesh s;
    s.num_vertices = m.num_vertices;
    for (uint32_t c : order) {
        const uint32_t *p = m.points.data() + 3 * (size_t)c;
        unsigned r = rng() % 3;
        s.tri(perm[p[r]], perm[p[(r + 1) % 3]], perm[p[(r + 2) % 3]]);
    }
    return s;
}

std::vector<uint8_t> encode4(const OMesh &m)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__cells c = m.cells();
    stm__buf buf;
    stm__buf_init(&buf, &mem);
    char detail[STM__DETAIL_SIZE] = "";
    REQUIRE(stm__conn_order_applicable(&c));
    stm_status st = stm__conn_order_encode(&mem, &c, &buf, detail);
    INFO(detail);
    REQUIRE(st == STM_OK);
    std::vector<uint8_t> out(buf.data, buf.data + buf.size);
    stm__buf_free(&buf);
    return out;
}

size_t encode2_size(const OMesh &m)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__cells c = m.cells();
    stm__buf buf;
    stm__buf_init(&buf, &mem);
    char detail[STM__DETAIL_SIZE] = "";
    REQUIRE(stm__conn_encode(&mem, &c, &buf, detail) == STM_OK);
    size_t n = buf.size;
    stm__buf_free(&buf);
    return n;
}

// The encoding-3 part's length (bytes 1-4 of the stream).
size_t enc3_part(const std::vector<uint8_t> &b)
{
    return (size_t)b[1] | ((size_t)b[2] << 8) | ((size_t)b[3] << 16) | ((size_t)b[4] << 24);
}

// Decodes from an exactly sized heap copy (ASan sees any overread).
stm_status decode4(const std::vector<uint8_t> &bytes, uint32_t nv, size_t nc, size_t total,
                   OMesh *out)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    std::vector<uint8_t> copy(bytes);
    stm__cells c;
    char detail[STM__DETAIL_SIZE] = "";
    stm_status st = stm__conn_order_decode(&mem, copy.empty() ? nullptr : copy.data(),
                                           copy.size(), nv, nc, total, &c, detail);
    if (st == STM_OK) {
        REQUIRE(c.num_cells == nc);
        REQUIRE(stm__cells_validate(nv, nc, c.types, c.offsets, c.points, detail) == STM_OK);
        for (size_t k = 0; k < total; k++)
            REQUIRE(c.points[k] < nv);
        if (out) {
            out->num_vertices = nv;
            out->types.assign(c.types, c.types + nc);
            out->offsets.assign(c.offsets, c.offsets + nc + 1);
            out->points.assign(c.points, c.points + total);
        }
        stm__cells_free(&mem, &c);
    } else {
        INFO(detail);
        REQUIRE((st == STM_ERROR_CORRUPT || st == STM_ERROR_OUT_OF_MEMORY));
        REQUIRE(detail[0] != '\0');
        REQUIRE(c.types == nullptr);
        REQUIRE(c.offsets == nullptr);
        REQUIRE(c.points == nullptr);
    }
    return st;
}

std::vector<uint8_t> round_trip4(const OMesh &m)
{
    std::vector<uint8_t> bytes = encode4(m);
    OMesh back;
    REQUIRE(decode4(bytes, m.num_vertices, m.types.size(), m.points.size(), &back) == STM_OK);
    REQUIRE(back.types == m.types);
    REQUIRE(back.offsets == m.offsets);
    REQUIRE(back.points == m.points);
    return bytes;
}

OMesh grid(const stmtest::Animation &a) { return from_animation(a); }

// Counts live blocks and bytes and their peak; fails the fail_at-th allocation.
struct CountingAlloc {
    long allocations = 0, live = 0, fail_at = 0;
    size_t live_bytes = 0, peak_bytes = 0;
    stm_allocator hooks;
    CountingAlloc()
    {
        hooks.opaque = this;
        hooks.alloc = [](void *o, size_t n) -> void * {
            auto *c = static_cast<CountingAlloc *>(o);
            if (++c->allocations == c->fail_at)
                return nullptr;
            auto *p = static_cast<unsigned char *>(std::malloc(n + 16));
            if (!p)
                return nullptr;
            std::memcpy(p, &n, sizeof(n));
            c->live++;
            c->live_bytes += n;
            c->peak_bytes = std::max(c->peak_bytes, c->live_bytes);
            return p + 16;
        };
        hooks.free = [](void *o, void *p) {
            if (!p)
                return;
            auto *c = static_cast<CountingAlloc *>(o);
            auto *base = static_cast<unsigned char *>(p) - 16;
            size_t n;
            std::memcpy(&n, base, sizeof(n));
            c->live--;
            c->live_bytes -= n;
            std::free(base);
        };
    }
};

} // namespace

TEST_CASE("conn_order encoding 4: the shared meshes round-trip in their order below encoding 2",
          "[conn_order]")
{
    std::printf("| mesh | triangles | enc. 2 | enc. 3 | enc. 4 | mode | enc. 2 shuffled | "
                "enc. 3 shuffled | enc. 4 shuffled |\n");
    for (const std::string &name : stmtest::dataset_names()) {
        stmtest::Animation a = stmtest::load_dataset(name, 1);
        OMesh m = from_animation(a);
        const double nt = (double)m.types.size();
        std::vector<uint8_t> b4 = round_trip4(m);
        double bits4 = 8.0 * (double)b4.size() / nt, bits3 = 8.0 * (double)enc3_part(b4) / nt;
        double bits2 = 8.0 * (double)encode2_size(m) / nt;
        OMesh s = shuffled(m, 7);
        std::vector<uint8_t> s4 = round_trip4(s);
        double sbits4 = 8.0 * (double)s4.size() / nt, sbits3 = 8.0 * (double)enc3_part(s4) / nt;
        double sbits2 = 8.0 * (double)encode2_size(s) / nt;
        std::printf("| %s | %zu | %.2f | %.2f | %.2f | %d | %.2f | %.2f | %.2f |\n",
                    name.c_str(), m.types.size(), bits2, bits3, bits4, (int)b4[0], sbits2,
                    sbits3, sbits4);
        WARN(name << ": encoding 2 " << bits2 << " bits/tri, encoding 4 " << bits4
                  << " (its encoding-3 part " << bits3 << ", mode " << (int)b4[0]
                  << "); shuffled: encoding 2 " << sbits2 << ", encoding 4 " << sbits4);
        CHECK(bits4 < bits2);
        CHECK(sbits4 < sbits2);
    }
}

TEST_CASE("conn_order encoding 4: shuffled ids and cells and rotated cells round-trip",
          "[conn_order]")
{
    stmtest::Animation a = stmtest::load_dataset("cow", 1);
    OMesh m = from_animation(a);
    std::mt19937 rng(3);
    SECTION("vertex ids only")
    {
        std::vector<uint32_t> perm(m.num_vertices);
        std::iota(perm.begin(), perm.end(), 0u);
        std::shuffle(perm.begin(), perm.end(), rng);
        OMesh s = m;
        for (uint32_t &id : s.points)
            id = perm[id];
        round_trip4(s);
    }
    SECTION("cell order only")
    {
        std::vector<uint32_t> order(m.types.size());
        std::iota(order.begin(), order.end(), 0u);
        std::shuffle(order.begin(), order.end(), rng);
        OMesh s;
        s.num_vertices = m.num_vertices;
        for (uint32_t c : order)
            s.tri(m.points[3 * c], m.points[3 * c + 1], m.points[3 * c + 2]);
        round_trip4(s);
    }
    SECTION("rotations only")
    {
        OMesh s;
        s.num_vertices = m.num_vertices;
        for (size_t c = 0; c < m.types.size(); c++) {
            unsigned r = rng() % 3;
            const uint32_t *p = m.points.data() + 3 * c;
            s.tri(p[r], p[(r + 1) % 3], p[(r + 2) % 3]);
        }
        round_trip4(s);
    }
    SECTION("everything, several seeds")
    {
        for (unsigned seed = 20; seed < 23; seed++)
            round_trip4(shuffled(m, seed));
    }
}

TEST_CASE("conn_order encoding 4: small and odd meshes round-trip", "[conn_order]")
{
    SECTION("one triangle, in every rotation, ids anywhere below 3")
    {
        for (uint32_t r = 0; r < 3; r++) {
            OMesh t;
            t.num_vertices = 3;
            uint32_t p[3] = {2, 0, 1};
            t.tri(p[r], p[(r + 1) % 3], p[(r + 2) % 3]);
            round_trip4(t);
        }
        OMesh big;
        big.num_vertices = 1000; // ids below min(V, 3 T) = 3
        big.tri(1, 2, 0);
        round_trip4(big);
    }
    SECTION("no cells")
    {
        OMesh e;
        e.num_vertices = 5;
        round_trip4(e);
    }
    SECTION("two components, interleaved")
    {
        OMesh m;
        m.num_vertices = 8;
        m.tri(0, 1, 2);
        m.tri(4, 5, 6);
        m.tri(2, 1, 3);
        m.tri(6, 5, 7);
        round_trip4(m);
    }
    SECTION("non-manifold edges: a book and a bow tie")
    {
        OMesh m;
        m.num_vertices = 12;
        for (uint32_t i = 2; i < 8; i++)
            m.tri(i % 2 ? 0 : 1, i % 2 ? 1 : 0, i);
        m.tri(8, 9, 0);
        m.tri(10, 11, 0);
        m.tri(1, 0, 2); // the same triangle twice, reversed
        m.tri(0, 1, 2);
        round_trip4(m);
    }
    SECTION("unused vertices among and after the used ones")
    {
        OMesh m;
        m.num_vertices = 40;
        m.tri(3, 7, 11);
        m.tri(7, 3, 0);
        m.tri(11, 7, 5);
        m.tri(5, 7, 8);
        round_trip4(m);
        OMesh n = m;
        n.num_vertices = 12; // L = min(V, 3 T) = 12: ids 1, 2, 4, 6, 9, 10 unused below it
        round_trip4(n);
        n.tri(1, 2, 4); // 5 cells, V = 12 < 15: L = V
        round_trip4(n);
    }
    SECTION("degenerate triangles")
    {
        OMesh m;
        m.num_vertices = 6;
        m.tri(0, 0, 1);
        m.tri(0, 1, 2);
        m.tri(3, 3, 3);
        m.tri(2, 1, 2);
        m.tri(4, 5, 5);
        round_trip4(m);
    }
    SECTION("generated grids, as generated and shuffled")
    {
        OMesh w = grid(stmtest::make_wave(40, 30, 1));
        std::vector<uint8_t> b = round_trip4(w);
        WARN("make_wave 40x30: " << 8.0 * (double)b.size() / (double)w.types.size()
                                 << " bits/tri (encoding 2 "
                                 << 8.0 * (double)encode2_size(w) / (double)w.types.size()
                                 << ")");
        round_trip4(shuffled(w, 1));
        round_trip4(grid(stmtest::make_wave(2, 2, 1)));
        round_trip4(shuffled(grid(stmtest::make_wave(7, 3, 1)), 4));
    }
    SECTION("random triangles on few vertices (many on each edge)")
    {
        std::mt19937 rng(9);
        for (int trial = 0; trial < 50; trial++) {
            OMesh m;
            m.num_vertices = 3 + rng() % 20;
            size_t n = 1 + rng() % 200;
            for (size_t c = 0; c < n; c++) {
                uint32_t lim = std::min<uint32_t>(m.num_vertices, (uint32_t)(3 * n));
                m.tri(rng() % lim, rng() % lim, rng() % lim);
            }
            round_trip4(m);
        }
    }
    SECTION("a fan and a book of many triangles (capped scans)")
    {
        OMesh f;
        const uint32_t n = 3000;
        f.num_vertices = n + 2;
        for (uint32_t i = 0; i < n; i++)
            f.tri(0, i + 1, i + 2);
        round_trip4(f);
        round_trip4(shuffled(f, 2));
        OMesh b;
        b.num_vertices = n + 2;
        for (uint32_t i = 0; i < n; i++)
            b.tri(i % 2 ? 1 : 0, i % 2 ? 0 : 1, i + 2);
        round_trip4(shuffled(b, 3));
    }
}

TEST_CASE("conn_order encoding 4: only meshes encoding 3 can code", "[conn_order]")
{
    OMesh far;
    far.num_vertices = 10;
    far.tri(0, 1, 9); // 9 >= 3 T
    stm__cells c = far.cells();
    CHECK(!stm__conn_order_applicable(&c));
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__buf buf;
    stm__buf_init(&buf, &mem);
    char detail[STM__DETAIL_SIZE] = "";
    CHECK(stm__conn_order_encode(&mem, &c, &buf, detail) == STM_ERROR_NUMERIC);
    stm__buf_free(&buf);
    stmtest::Animation a = stmtest::load_dataset("bone", 1);
    OMesh m = from_animation(a);
    stm__cells mc = m.cells();
    CHECK(stm__conn_order_applicable(&mc) == stm__conn_trav_applicable(&mc));
}

TEST_CASE("conn_order encoding 4 decoder: truncated and bit-flipped and garbage streams fail cleanly",
          "[conn_order][hostile]")
{
    std::vector<OMesh> meshes;
    meshes.push_back(from_animation(stmtest::load_dataset("bone", 1)));
    meshes.push_back(shuffled(from_animation(stmtest::load_dataset("robot-dance", 1)), 5));
    OMesh small;
    small.num_vertices = 30;
    small.tri(0, 1, 2);
    small.tri(2, 1, 3);
    small.tri(7, 8, 9);
    small.tri(3, 1, 0);
    small.tri(9, 8, 4);
    meshes.push_back(small);
    for (size_t mi = 0; mi < meshes.size(); mi++) {
        const OMesh &m = meshes[mi];
        std::vector<uint8_t> bytes = round_trip4(m);
        const uint32_t nv = m.num_vertices;
        const size_t nc = m.types.size(), total = m.points.size();
        // Every truncation (of the largest stream: every 7th).
        size_t stride = bytes.size() > 2000 ? 7 : 1;
        for (size_t n = 0; n < bytes.size(); n += stride) {
            std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + (long)n);
            decode4(cut, nv, nc, total, nullptr);
        }
        if (bytes.size() > 40) {
            std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + (long)(bytes.size() / 2));
            CHECK(decode4(cut, nv, nc, total, nullptr) == STM_ERROR_CORRUPT);
        }
        // Bit flips anywhere, and in the permutation part only (behind the encoding-3
        // part, so that its decoder runs on valid traversal cells).
        std::mt19937 rng(11 + (unsigned)mi);
        size_t e3 = enc3_part(bytes) + 5;
        int ok = 0, trials = bytes.size() > 2000 ? 700 : 2000;
        for (int trial = 0; trial < trials; trial++) {
            std::vector<uint8_t> bad(bytes);
            int flips = 1 + (int)(rng() % 3);
            for (int f = 0; f < flips; f++) {
                size_t at = trial % 2 && bytes.size() > e3
                                ? e3 + rng() % (bytes.size() - e3)
                                : rng() % bad.size();
                bad[at] ^= (uint8_t)(1u << (rng() % 8));
            }
            ok += decode4(bad, nv, nc, total, nullptr) == STM_OK;
        }
        WARN("mesh " << mi << ": " << bytes.size() << " bytes, " << ok
                     << " of " << trials
                     << " bit-flipped streams decoded to valid cells");
        CHECK(decode4(bytes, nv, nc, total + 1, nullptr) == STM_ERROR_CORRUPT);
        CHECK(decode4(bytes, 0, nc, total, nullptr) == STM_ERROR_CORRUPT);
        CHECK(decode4(bytes, nv, 100 * nc, 300 * nc, nullptr) == STM_ERROR_CORRUPT);
        OMesh back;
        REQUIRE(decode4(bytes, 1u << 30, nc, total, &back) == STM_OK);
        // Other mode byte, lengths beyond the stream.
        std::vector<uint8_t> bad(bytes);
        bad[0] = 2;
        CHECK(decode4(bad, nv, nc, total, nullptr) == STM_ERROR_CORRUPT);
        bad = bytes;
        bad[0] ^= 1;
        decode4(bad, nv, nc, total, nullptr);
        bad = bytes;
        bad[4] = 0xff;
        CHECK(decode4(bad, nv, nc, total, nullptr) == STM_ERROR_CORRUPT);
    }
    std::mt19937 rng(5);
    for (int trial = 0; trial < 3000; trial++) {
        std::vector<uint8_t> junk(rng() % 400);
        for (uint8_t &b : junk)
            b = (uint8_t)rng();
        if (junk.size() >= 5 && trial % 2) { // a plausible header
            junk[0] = (uint8_t)(rng() % 2);
            uint32_t len = (uint32_t)(rng() % (junk.size() - 4));
            junk[1] = (uint8_t)len;
            junk[2] = (uint8_t)(len >> 8);
            junk[3] = junk[4] = 0;
        }
        uint32_t v = 1 + rng() % 3000;
        size_t cells = rng() % 1000;
        decode4(junk, v, cells, 3 * cells, nullptr);
    }
}

TEST_CASE("conn_order encoding 4 decoder: timing of the shared meshes", "[conn_order][.timing]")
{
    for (const std::string &name : stmtest::dataset_names()) {
        stmtest::Animation a = stmtest::load_dataset(name, 1);
        OMesh m = from_animation(a);
        stm__mem mem;
        stm__mem_init(&mem, nullptr);
        char detail[STM__DETAIL_SIZE] = "";
        stm__cells c0 = m.cells(), tc;
        uint32_t *vo = nullptr, *co = nullptr;
        REQUIRE(stm__conn_trav_order(&mem, &c0, &tc, &vo, &co, detail) == STM_OK);
        stm__buf b2, b3, b4;
        stm__buf_init(&b2, &mem);
        stm__buf_init(&b3, &mem);
        stm__buf_init(&b4, &mem);
        REQUIRE(stm__conn_encode(&mem, &c0, &b2, detail) == STM_OK);
        REQUIRE(stm__conn_trav_encode(&mem, &tc, &b3, detail) == STM_OK);
        REQUIRE(stm__conn_order_encode(&mem, &c0, &b4, detail) == STM_OK);
        std::vector<double> t2, t3, t4;
        auto ms = [](std::chrono::steady_clock::time_point s) {
            return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() -
                                                             s)
                .count();
        };
        for (int k = 0; k < 15; k++) {
            stm__cells out;
            auto s = std::chrono::steady_clock::now();
            REQUIRE(stm__conn_decode(&mem, b2.data, b2.size, m.num_vertices, m.types.size(),
                                     m.points.size(), &out, detail) == STM_OK);
            t2.push_back(ms(s));
            stm__cells_free(&mem, &out);
            s = std::chrono::steady_clock::now();
            REQUIRE(stm__conn_trav_decode(&mem, b3.data, b3.size, m.num_vertices,
                                          m.types.size(), m.points.size(), &out,
                                          detail) == STM_OK);
            t3.push_back(ms(s));
            stm__cells_free(&mem, &out);
            s = std::chrono::steady_clock::now();
            REQUIRE(stm__conn_order_decode(&mem, b4.data, b4.size, m.num_vertices,
                                           m.types.size(), m.points.size(), &out,
                                           detail) == STM_OK);
            t4.push_back(ms(s));
            stm__cells_free(&mem, &out);
        }
        std::vector<double> e2, e4;
        for (int k = 0; k < 15; k++) {
            stm__buf b;
            stm__buf_init(&b, &mem);
            auto s = std::chrono::steady_clock::now();
            REQUIRE(stm__conn_encode(&mem, &c0, &b, detail) == STM_OK);
            e2.push_back(ms(s));
            stm__buf_free(&b);
            stm__buf_init(&b, &mem);
            s = std::chrono::steady_clock::now();
            REQUIRE(stm__conn_order_encode(&mem, &c0, &b, detail) == STM_OK);
            e4.push_back(ms(s));
            stm__buf_free(&b);
        }
        std::sort(t2.begin(), t2.end());
        std::sort(t3.begin(), t3.end());
        std::sort(t4.begin(), t4.end());
        std::sort(e2.begin(), e2.end());
        std::sort(e4.begin(), e4.end());
        std::printf("| %s | %.2f ms | %.2f ms | %.2f ms | encode %.2f ms | %.2f ms |\n",
                    name.c_str(), t2[7], t3[7], t4[7], e2[7], e4[7]);
        WARN(name << ": decode median enc2 (input order) " << t2[7] << " ms, enc3 (reordered) "
                  << t3[7] << " ms, enc4 (input order) " << t4[7] << " ms");
        stm__buf_free(&b2);
        stm__buf_free(&b3);
        stm__buf_free(&b4);
        stm__cells_free(&mem, &tc);
        stm__free(&mem, vo);
        stm__free(&mem, co);
    }
}

TEST_CASE("conn_order encoding 4: every allocation failing and the decoder's peak memory",
          "[conn_order][robustness]")
{
    OMesh m = shuffled(grid(stmtest::make_wave(9, 7, 1)), 6);
    std::vector<uint8_t> bytes = round_trip4(m);
    const size_t nc = m.types.size();
    char detail[STM__DETAIL_SIZE];
    for (int pass = 0; pass < 2; pass++) {
        long n = 1;
        for (;; n++) {
            CountingAlloc ca;
            ca.fail_at = n;
            stm__mem mem;
            stm__mem_init(&mem, &ca.hooks);
            stm_status st;
            detail[0] = '\0';
            if (pass == 0) {
                stm__cells c = m.cells();
                stm__buf buf;
                stm__buf_init(&buf, &mem);
                st = stm__conn_order_encode(&mem, &c, &buf, detail);
                if (st == STM_OK)
                    REQUIRE(std::vector<uint8_t>(buf.data, buf.data + buf.size) == bytes);
                stm__buf_free(&buf);
            } else {
                stm__cells out;
                st = stm__conn_order_decode(&mem, bytes.data(), bytes.size(), m.num_vertices,
                                            nc, 3 * nc, &out, detail);
                if (st == STM_OK) {
                    REQUIRE(std::vector<uint32_t>(out.points, out.points + 3 * nc) == m.points);
                    stm__cells_free(&mem, &out);
                } else {
                    REQUIRE(out.points == nullptr);
                }
            }
            REQUIRE(ca.live == 0);
            if (st == STM_OK)
                break;
            REQUIRE(st == STM_ERROR_OUT_OF_MEMORY);
            REQUIRE(detail[0] != '\0');
        }
        WARN((pass ? "decode: " : "encode: ") << n - 1 << " allocation failures injected");
    }
    for (const char *name : {"bone", "samba"}) {
        OMesh big = from_animation(stmtest::load_dataset(name, 1));
        std::vector<uint8_t> b = encode4(big);
        CountingAlloc ca;
        stm__mem mem;
        stm__mem_init(&mem, &ca.hooks);
        stm__cells out;
        REQUIRE(stm__conn_order_decode(&mem, b.data(), b.size(), big.num_vertices,
                                       big.types.size(), big.points.size(), &out,
                                       detail) == STM_OK);
        stm__cells_free(&mem, &out);
        double per_point = (double)ca.peak_bytes / (double)big.points.size();
        WARN(name << ": decoder peak " << ca.peak_bytes << " bytes, " << per_point
                  << " per point id");
        CHECK(per_point < 48.0);
    }
}

TEST_CASE("conn_order encoding 4: the stream of a small mesh is pinned", "[conn_order]")
{
    // Any change of the stream (the models, the candidate lists, the caps) shows here;
    // a round trip alone cannot see it, the encoder and the decoder share their code.
    OMesh m = shuffled(grid(stmtest::make_wave(9, 7, 1)), 6);
    std::vector<uint8_t> b = encode4(m);
    std::string hex;
    char h[3];
    for (uint8_t x : b) {
        std::snprintf(h, sizeof(h), "%02x", x);
        hex += h;
    }
    std::printf("pinned: %s\n", hex.c_str());
    CHECK(hex == PINNED_WAVE_9_7);
}

namespace {

// Sets the header's minor version and repairs the header's CRC (its last 4 bytes).
void set_minor(std::vector<uint8_t> &b, uint8_t minor)
{
    stmtest::set_format_minor(b, minor);
}

// The u32 encoding of the file's CONN chunk (right after the header).
uint32_t conn_encoding(const std::vector<uint8_t> &b)
{
    uint32_t hsize = b[12] | b[13] << 8 | b[14] << 16 | (uint32_t)b[15] << 24;
    REQUIRE(b.size() >= hsize + 28);
    REQUIRE(std::memcmp(b.data() + hsize, "CONN", 4) == 0);
    return b[hsize + 24] | b[hsize + 25] << 8 | b[hsize + 26] << 16 |
           (uint32_t)b[hsize + 27] << 24;
}

} // namespace

TEST_CASE("conn_order encoding 4 in a file: written when shorter, read back bit for bit, "
          "refused under an older header",
          "[conn_order][hostile]")
{
    const stmtest::Params trajectory = {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                        {STM_PARAM_TARGET_KG, 0.5}};
    for (const std::string &name : {std::string("bone"), std::string("vellum-cloth")}) {
        INFO(name);
        stmtest::Animation a = stmtest::load_dataset(name, 4);
        std::vector<uint8_t> bytes = stmtest::encode(a, trajectory);
        REQUIRE(bytes[10] == 8); // codec 3's files are 1.8 (encoding 4 came with 1.7)
        REQUIRE(conn_encoding(bytes) == 4);
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        REQUIRE(stm_decoder_format_version(dec) == 256 + 8);
        std::vector<uint8_t> types(stm_decoder_num_cells(dec));
        std::vector<uint32_t> offsets(types.size() + 1), conn(stm_decoder_connectivity_size(dec));
        REQUIRE(stm_decoder_get_cells(dec, types.data(), offsets.data(), conn.data()) == STM_OK);
        CHECK(types == a.cell_types);
        CHECK(offsets == a.cell_offsets);
        CHECK(conn == a.connectivity);
        // Shorter than encoding 2 would have been (24 chunk header + 16 bytes before
        // the stream).
        CHECK(stm_decoder_connectivity_bytes(dec) - 40 < encode2_size(from_animation(a)));
        stm_decoder_free(dec);
        // Under a 1.6 header (no 1.6 writer wrote encoding 4): corrupt at open, with a
        // detail that says where.
        std::vector<uint8_t> old(bytes);
        set_minor(old, 6);
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        CHECK(stm_decoder_open_memory(dec, old.data(), old.size()) == STM_ERROR_CORRUPT);
        CHECK(std::string(stm_decoder_error_detail(dec)).find("connectivity") !=
              std::string::npos);
        // A newer minor version: unsupported, as a 1.6 reader says of this file.
        set_minor(old, STM_FORMAT_VERSION_MINOR + 1);
        CHECK(stm_decoder_open_memory(dec, old.data(), old.size()) == STM_ERROR_UNSUPPORTED);
        stm_decoder_free(dec);
    }
    // Cells other than triangles keep encoding 2 (format 1.8: codec 3).
    stmtest::Animation quads = stmtest::make_fe_mesh(STM_CELL_QUAD, 6, 3);
    std::vector<uint8_t> qb = stmtest::encode(quads, trajectory);
    CHECK(qb[10] == 8);
    CHECK(conn_encoding(qb) == 2);
    // The paper's codec writes encoding 1 (zlib) and 1.6.
    stmtest::Animation tri = stmtest::load_dataset("bone", 4);
    std::vector<uint8_t> pb = stmtest::encode(tri, {{STM_PARAM_CODEC, STM_CODEC_PAPER}});
    CHECK(pb[10] == 6);
    CHECK(conn_encoding(pb) == 1);
}

namespace {

// The meshes whose encoding-4 streams are pinned by their CRC-32 below: the seven
// shared meshes as given and shuffled (seed 7), and synthetic meshes that take the
// coder's other paths (grids, a fan and a book of 3000 triangles past the capped
// scans, non-manifold edges, degenerate and repeated triangles, random meshes of many
// triangles on few vertices).
std::vector<std::pair<std::string, OMesh>> pinned_meshes()
{
    std::vector<std::pair<std::string, OMesh>> v;
    for (const std::string &name : stmtest::dataset_names()) {
        OMesh m = from_animation(stmtest::load_dataset(name, 1));
        v.emplace_back(name, m);
        v.emplace_back(name + "-shuffled7", shuffled(m, 7));
    }
    OMesh w = grid(stmtest::make_wave(40, 30, 1));
    v.emplace_back("wave40x30", w);
    v.emplace_back("wave40x30-shuffled1", shuffled(w, 1));
    OMesh f, b, nm, dg;
    const uint32_t n = 3000;
    f.num_vertices = b.num_vertices = n + 2;
    for (uint32_t i = 0; i < n; i++) {
        f.tri(0, i + 1, i + 2);
        b.tri(i % 2 ? 1 : 0, i % 2 ? 0 : 1, i + 2);
    }
    v.emplace_back("fan3000", f);
    v.emplace_back("fan3000-shuffled2", shuffled(f, 2));
    v.emplace_back("book3000", b);
    v.emplace_back("book3000-shuffled3", shuffled(b, 3));
    nm.num_vertices = 12;
    for (uint32_t i = 2; i < 8; i++)
        nm.tri(i % 2 ? 0 : 1, i % 2 ? 1 : 0, i);
    nm.tri(8, 9, 0);
    nm.tri(10, 11, 0);
    nm.tri(1, 0, 2);
    nm.tri(0, 1, 2);
    v.emplace_back("book-bowtie", nm);
    dg.num_vertices = 6;
    dg.tri(0, 0, 1);
    dg.tri(0, 1, 2);
    dg.tri(3, 3, 3);
    dg.tri(2, 1, 2);
    dg.tri(4, 5, 5);
    v.emplace_back("degenerate", dg);
    std::mt19937 rng(9);
    for (int trial = 0; trial < 20; trial++) {
        OMesh m;
        m.num_vertices = 3 + rng() % 20;
        size_t nc = 1 + rng() % 200;
        for (size_t c = 0; c < nc; c++) {
            uint32_t lim = std::min<uint32_t>(m.num_vertices, (uint32_t)(3 * nc));
            m.tri(rng() % lim, rng() % lim, rng() % lim);
        }
        v.emplace_back("random" + std::to_string(trial), m);
    }
    return v;
}

uint32_t crc_of(const void *data, size_t size)
{
    return (uint32_t)crc32(crc32(0, nullptr, 0), static_cast<const Bytef *>(data), (uInt)size);
}

} // namespace

// The stream sizes and CRC-32s of the encoder as of library 0.11.0 (format 1.7): the
// stream is fixed, so any speed-up of the coder must leave every one of them as it is.
// STM_CONN4_DUMP=dir also writes every stream to dir/NAME.bin (to compare with cmp).
TEST_CASE("conn_order encoding 4: the streams of the shared and synthetic meshes are pinned",
          "[conn_order]")
{
    static const struct {
        const char *name;
        size_t size;
        uint32_t crc;
    } pinned[] = {
        {"bone", 1522, 0x3b446121u},
        {"bone-shuffled7", 3389, 0xf1ce868eu},
        {"chicken", 9069, 0x96969bc0u},
        {"chicken-shuffled7", 14925, 0xf3ac26bfu},
        {"cow", 6190, 0xec78ad7au},
        {"cow-shuffled7", 14854, 0x8e95a9b3u},
        {"horse-gallop", 14609, 0x862d42d8u},
        {"horse-gallop-shuffled7", 47106, 0x21de321fu},
        {"robot-dance", 2812, 0xc336843du},
        {"robot-dance-shuffled7", 8182, 0x9e7cfa62u},
        {"samba", 33279, 0x280520c6u},
        {"samba-shuffled7", 56696, 0xf97ffd40u},
        {"vellum-cloth", 13612, 0xf5ebfe6bu},
        {"vellum-cloth-shuffled7", 15317, 0x2814bdcdu},
        {"wave40x30", 476, 0x9ad42067u},
        {"wave40x30-shuffled1", 5332, 0xfd9269e7u},
        {"fan3000", 65, 0x74438f99u},
        {"fan3000-shuffled2", 9185, 0x1b464cb5u},
        {"book3000", 6265, 0x8a3b2d3du},
        {"book3000-shuffled3", 11725, 0x5f40f7ddu},
        {"book-bowtie", 28, 0x6517210eu},
        {"degenerate", 13, 0x13eda956u},
        {"random0", 522, 0x5baa5522u},
        {"random1", 72, 0x78414093u},
        {"random2", 127, 0x1ab8a226u},
        {"random3", 405, 0xb58223bfu},
        {"random4", 271, 0x2c30b250u},
        {"random5", 91, 0xd1dc7b82u},
        {"random6", 209, 0xbb90d022u},
        {"random7", 20, 0x67b6eebau},
        {"random8", 368, 0xdb1b57d6u},
        {"random9", 155, 0x1d0fbc17u},
        {"random10", 30, 0x5c408209u},
        {"random11", 544, 0x4be5a221u},
        {"random12", 314, 0x7357e5deu},
        {"random13", 242, 0x0d134112u},
        {"random14", 516, 0xbcd83012u},
        {"random15", 105, 0xc85137ceu},
        {"random16", 266, 0xcd8e4298u},
        {"random17", 338, 0xc209153du},
        {"random18", 261, 0x245837e7u},
        {"random19", 87, 0x92c058fbu},
    };
    const char *dump = std::getenv("STM_CONN4_DUMP");
    for (const auto &nm : pinned_meshes()) {
        std::vector<uint8_t> b = round_trip4(nm.second);
        uint32_t crc = crc_of(b.data(), b.size());
        std::printf("        {\"%s\", %zu, 0x%08xu},\n", nm.first.c_str(), b.size(), crc);
        if (dump) {
            std::string path = std::string(dump) + "/" + nm.first + ".bin";
            FILE *fp = std::fopen(path.c_str(), "wb");
            REQUIRE(fp);
            REQUIRE(std::fwrite(b.data(), 1, b.size(), fp) == b.size());
            std::fclose(fp);
        }
        bool found = false;
        for (const auto &p : pinned)
            if (nm.first == p.name) {
                found = true;
                INFO(nm.first);
                CHECK(b.size() == p.size);
                CHECK(crc == p.crc);
            }
        INFO(nm.first << " is not in the table");
        CHECK(found);
    }
}

// A digest of what the decoder makes of damaged streams (truncations, bit flips, random
// bytes): the status of each and the cells of those that decode.  Not a check: run it
// with two builds of the decoder and compare the printed digests (a change of the
// decoder that keeps the stream must also keep what it does with any other input).
TEST_CASE("conn_order encoding 4 decoder: digest of its answers to damaged streams",
          "[conn_order][.digest]")
{
    uint32_t digest = 0;
    long ok = 0, total = 0;
    auto fold = [&](const std::vector<uint8_t> &bytes, uint32_t nv, size_t nc) {
        OMesh back;
        stm_status st = decode4(bytes, nv, nc, 3 * nc, &back);
        digest = (uint32_t)crc32(digest, reinterpret_cast<const Bytef *>(&st), sizeof(st));
        if (st == STM_OK) {
            digest = (uint32_t)crc32(digest, reinterpret_cast<const Bytef *>(back.points.data()),
                                     (uInt)(back.points.size() * sizeof(uint32_t)));
            ok++;
        }
        total++;
    };
    std::mt19937 rng(12);
    for (const auto &nm : pinned_meshes()) {
        const OMesh &m = nm.second;
        std::vector<uint8_t> bytes = encode4(m);
        const size_t nc = m.types.size(), e3 = enc3_part(bytes) + 5;
        const int trials = bytes.size() > 4000 ? 60 : 300;
        for (int trial = 0; trial < trials; trial++) {
            std::vector<uint8_t> bad(bytes);
            int flips = 1 + (int)(rng() % 3);
            for (int f = 0; f < flips; f++) {
                size_t at = trial % 4 && bytes.size() > e3 ? e3 + rng() % (bytes.size() - e3)
                                                           : rng() % bad.size();
                bad[at] ^= (uint8_t)(1u << (rng() % 8));
            }
            if (trial % 5 == 0)
                bad.resize(e3 + rng() % (bad.size() - e3 + 1));
            fold(bad, m.num_vertices, nc);
        }
        if (bytes.size() > e3)
            for (int trial = 0; trial < 20; trial++) {
                std::vector<uint8_t> junk(bytes.begin(), bytes.begin() + (long)e3);
                junk.resize(bytes.size());
                for (size_t k = e3; k < junk.size(); k++)
                    junk[k] = (uint8_t)rng();
                fold(junk, m.num_vertices, nc);
            }
    }
    std::printf("damaged streams: %ld, decoded to cells: %ld, digest %08x\n", total, ok, digest);
    WARN("damaged streams " << total << ", decoded " << ok << ", digest " << std::hex << digest);
}
