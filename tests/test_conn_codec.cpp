// The range-coded connectivity (conn_codec.h, docs/connectivity.md): exact round trips
// of synthetic and real meshes of every cell type, and decoding of truncated and
// garbage streams, which must fail cleanly or give valid cells.
extern "C" {
#include "coding/conn_codec.h"
}

#include "cell_list.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace {

using Mesh = stmtest::CellList;

Mesh from_animation(const stmtest::Animation &a) { return stmtest::cells_of(a); }

std::vector<uint8_t> encode(const Mesh &m)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    REQUIRE(stm__cells_validate(m.num_vertices, m.types.size(), m.types.data(),
                                m.offsets.data(), m.points.data(), nullptr) == STM_OK);
    stm__cells c = m.cells();
    stm__buf buf;
    stm__buf_init(&buf, &mem);
    char detail[STM__DETAIL_SIZE] = "";
    stm_status st = stm__conn_encode(&mem, &c, &buf, detail);
    INFO(detail);
    REQUIRE(st == STM_OK);
    std::vector<uint8_t> out(buf.data, buf.data + buf.size);
    stm__buf_free(&buf);
    return out;
}

// Decodes from an exactly sized heap copy (so that ASan sees any overread); on success
// checks that the result is valid.
stm_status decode(const std::vector<uint8_t> &bytes, uint32_t nv, size_t nc, size_t total,
                  Mesh *out)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    std::vector<uint8_t> copy(bytes);
    stm__cells c;
    char detail[STM__DETAIL_SIZE] = "";
    stm_status st = stm__conn_decode(&mem, copy.empty() ? nullptr : copy.data(), copy.size(),
                                     nv, nc, total, &c, detail);
    if (st == STM_OK) {
        REQUIRE(c.num_cells == nc);
        REQUIRE(c.offsets[nc] == total);
        REQUIRE(stm__cells_validate(nv, nc, c.types, c.offsets, c.points, detail) == STM_OK);
        if (out) {
            out->num_vertices = nv;
            out->types.assign(c.types, c.types + nc);
            out->offsets.assign(c.offsets, c.offsets + nc + 1);
            out->points.assign(c.points, c.points + total);
        }
        stm__cells_free(&mem, &c);
    } else {
        REQUIRE((st == STM_ERROR_CORRUPT || st == STM_ERROR_OUT_OF_MEMORY));
        REQUIRE(c.types == nullptr);
        REQUIRE(c.offsets == nullptr);
        REQUIRE(c.points == nullptr);
    }
    return st;
}

// Encodes, decodes and compares; returns the stream.
std::vector<uint8_t> round_trip(const Mesh &m)
{
    std::vector<uint8_t> bytes = encode(m);
    Mesh back;
    REQUIRE(decode(bytes, m.num_vertices, m.types.size(), m.points.size(), &back) == STM_OK);
    REQUIRE(back.types == m.types);
    REQUIRE(back.offsets == m.offsets);
    REQUIRE(back.points == m.points);
    return bytes;
}

size_t zlib_size(const Mesh &m)
{
    std::vector<uint8_t> raw(m.types);
    auto put = [&raw](uint32_t v) {
        for (int i = 0; i < 4; i++)
            raw.push_back((uint8_t)(v >> (8 * i)));
    };
    for (size_t c = 0; c + 1 < m.offsets.size(); c++)
        put(m.offsets[c + 1] - m.offsets[c]);
    for (uint32_t p : m.points)
        put(p);
    uLongf n = compressBound((uLong)raw.size());
    std::vector<uint8_t> z(n);
    REQUIRE(compress2(z.data(), &n, raw.data(), (uLong)raw.size(), 9) == Z_OK);
    return n;
}

Mesh random_soup(uint32_t nv, size_t nt, uint32_t seed)
{
    std::mt19937 rng(seed);
    std::uniform_int_distribution<uint32_t> id(0, nv - 1);
    Mesh m;
    m.num_vertices = nv;
    for (size_t t = 0; t < nt; t++)
        m.add(STM_CELL_TRIANGLE, {id(rng), id(rng), id(rng)});
    return m;
}

// Every cell type, with local ids and some far jumps.
Mesh mixed_cells(uint32_t seed, size_t count)
{
    static const uint8_t kinds[] = {STM_CELL_VERTEX,   STM_CELL_LINE,       STM_CELL_POLY_LINE,
                                    STM_CELL_TRIANGLE, STM_CELL_POLYGON,    STM_CELL_QUAD,
                                    STM_CELL_TETRA,    STM_CELL_HEXAHEDRON, STM_CELL_WEDGE,
                                    STM_CELL_PYRAMID};
    std::mt19937 rng(seed);
    Mesh m;
    m.num_vertices = 5000;
    uint32_t cursor = 0;
    for (size_t c = 0; c < count; c++) {
        uint8_t type = kinds[rng() % 10];
        if (rng() % 4 == 0 && c > 0)
            type = m.types.back();
        int want = stm__cell_point_count(type);
        uint32_t n = want > 0 ? (uint32_t)want : (uint32_t)-want + rng() % 6;
        std::vector<uint32_t> ids;
        if (rng() % 16 == 0)
            cursor = rng() % m.num_vertices;
        for (uint32_t i = 0; i < n; i++)
            ids.push_back((cursor + rng() % 12) % m.num_vertices);
        cursor = (cursor + rng() % 5) % m.num_vertices;
        m.add(type, ids);
    }
    return m;
}

bool dataset_present(const std::string &name)
{
    std::ifstream f(std::string(STM_SHARED_DATA_DIR) + "/" + name + "/" + name + ".obj");
    return (bool)f;
}

}  // namespace

TEST_CASE("conn: the wave grid round trips compactly", "[conn]")
{
    Mesh m = from_animation(stmtest::make_wave(40, 30, 1));
    std::vector<uint8_t> bytes = round_trip(m);
    double bits = 8.0 * (double)bytes.size() / (double)m.types.size();
    INFO("bits per triangle " << bits);
    CHECK(bits < 5.0);  // measured 4.0 (the models are still adapting)
    CHECK(bytes.size() < zlib_size(m));
}

TEST_CASE("conn: random triangle soups round trip", "[conn]")
{
    for (uint32_t seed = 1; seed <= 4; seed++) {
        round_trip(random_soup(97, 300, seed));
        round_trip(random_soup(100000, 2000, seed));
        round_trip(random_soup(3, 50, seed));
    }
}

TEST_CASE("conn: every cell type, mixed", "[conn]")
{
    for (uint32_t seed = 1; seed <= 6; seed++)
        round_trip(mixed_cells(seed, 2000));
}

TEST_CASE("conn: polygons of 3 to 20 points and long poly-lines", "[conn]")
{
    Mesh m;
    m.num_vertices = 1000;
    std::mt19937 rng(7);
    for (int rep = 0; rep < 5; rep++)
        for (uint32_t n = 3; n <= 20; n++) {
            std::vector<uint32_t> ids;
            uint32_t start = rng() % 900;
            for (uint32_t i = 0; i < n; i++)
                ids.push_back(start + i);
            m.add(STM_CELL_POLYGON, ids);
            m.add(STM_CELL_POLYGON, ids);  // the same size twice
        }
    std::vector<uint32_t> line;
    for (uint32_t i = 0; i < 999; i++)
        line.push_back(i);
    m.add(STM_CELL_POLY_LINE, line);
    m.add(STM_CELL_POLY_LINE, {5, 4});
    round_trip(m);
}

TEST_CASE("conn: degenerate cells with repeated ids", "[conn]")
{
    Mesh m;
    m.num_vertices = 10;
    m.add(STM_CELL_TRIANGLE, {0, 0, 0});
    m.add(STM_CELL_TRIANGLE, {1, 1, 2});
    m.add(STM_CELL_QUAD, {2, 1, 2, 1});
    m.add(STM_CELL_POLYGON, {3, 3, 3, 3, 3, 3, 3});
    m.add(STM_CELL_HEXAHEDRON, {4, 4, 5, 5, 4, 4, 5, 5});
    m.add(STM_CELL_LINE, {9, 9});
    m.add(STM_CELL_VERTEX, {9});
    m.add(STM_CELL_VERTEX, {9});
    round_trip(m);
}

TEST_CASE("conn: zero cells and a single vertex", "[conn]")
{
    Mesh empty;
    empty.num_vertices = 12;
    std::vector<uint8_t> bytes = round_trip(empty);
    CHECK(bytes.size() <= 1);

    Mesh one;
    one.num_vertices = 1;
    one.add(STM_CELL_VERTEX, {0});
    round_trip(one);
    for (int i = 0; i < 20; i++)
        one.add(STM_CELL_TRIANGLE, {0, 0, 0});
    round_trip(one);
}

TEST_CASE("conn: huge id gaps and the largest vertex count", "[conn]")
{
    Mesh m;
    m.num_vertices = UINT32_MAX;
    m.add(STM_CELL_TRIANGLE, {0, UINT32_MAX - 1, 1u << 31});
    m.add(STM_CELL_TRIANGLE, {(1u << 31) - 1, 0x7FFFFFFFu, 0x80000001u});
    m.add(STM_CELL_TRIANGLE, {UINT32_MAX - 1, 0, 123456789u});
    m.add(STM_CELL_LINE, {3000000000u, 17});
    round_trip(m);

    Mesh g = random_soup(4000000000u, 500, 3);
    round_trip(g);
    Mesh h;
    h.num_vertices = 1u << 31;
    for (uint32_t i = 0; i < 200; i++)
        h.add(STM_CELL_TRIANGLE, {i * 10000000u, i * 10000000u + 1, (i * 2654435761u) >> 1});
    round_trip(h);
}

TEST_CASE("conn: the coding is deterministic", "[conn]")
{
    Mesh m = mixed_cells(11, 500);
    CHECK(encode(m) == encode(m));
}

TEST_CASE("conn: truncated and damaged streams fail cleanly", "[conn]")
{
    Mesh m = mixed_cells(5, 400);
    Mesh w = from_animation(stmtest::make_wave(20, 20, 1));
    for (const Mesh *src : {&m, &w}) {
        std::vector<uint8_t> bytes = encode(*src);
        size_t nc = src->types.size(), total = src->points.size();
        int corrupt = 0;
        for (size_t len = 0; len < bytes.size(); len += 1 + len / 16) {
            std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + (std::ptrdiff_t)len);
            if (decode(cut, src->num_vertices, nc, total, nullptr) == STM_ERROR_CORRUPT)
                corrupt++;
        }
        CHECK(corrupt > 0);
        std::mt19937 rng(9);
        for (int i = 0; i < 200; i++) {
            std::vector<uint8_t> bad(bytes);
            bad[rng() % bad.size()] ^= (uint8_t)(1u << (rng() % 8));
            decode(bad, src->num_vertices, nc, total, nullptr);
        }
        // Wrong counts from the caller.
        decode(bytes, src->num_vertices, nc, total + 1, nullptr);
        decode(bytes, src->num_vertices, nc + 1, total, nullptr);
        decode(bytes, 1, nc, total, nullptr);
        CHECK(decode(bytes, src->num_vertices, 0, total, nullptr) == STM_ERROR_CORRUPT);
    }
}

TEST_CASE("conn: random garbage decodes to an error or to valid cells", "[conn]")
{
    std::mt19937 rng(1234);
    for (int i = 0; i < 300; i++) {
        std::vector<uint8_t> junk(rng() % 200);
        for (auto &b : junk)
            b = (uint8_t)rng();
        uint32_t nv = 1 + rng() % (i % 3 == 0 ? 5u : 100000u);
        size_t nc = rng() % 100, total = nc == 0 ? 0 : rng() % 400;
        decode(junk, nv, nc, total, nullptr);
    }
    std::vector<uint8_t> none;
    CHECK(decode(none, 10, 0, 0, nullptr) == STM_OK);
    decode(none, 10, 5, 15, nullptr);
}

TEST_CASE("conn: bits per triangle on the shared meshes", "[conn]")
{
    // Measured (docs/connectivity.md) plus a margin of about 0.5 bit per triangle.
    const std::map<std::string, double> bound = {
        {"bone", 9.5},     {"chicken", 16.8}, {"cow", 12.8},         {"horse-gallop", 11.3},
        {"robot-dance", 11.3}, {"samba", 18.0}, {"vellum-cloth", 25.1}};
    for (const std::string &name : stmtest::dataset_names()) {
        if (!dataset_present(name) || !bound.count(name))
            continue;
        Mesh m = from_animation(stmtest::load_dataset(name, 1));
        std::vector<uint8_t> bytes = round_trip(m);
        double bits = 8.0 * (double)bytes.size() / (double)m.types.size();
        size_t z = zlib_size(m);
        INFO(name << ": " << bytes.size() << " bytes, " << bits << " bits per cell, zlib "
                  << z << " bytes");
        CHECK(bits < bound.at(name));
        CHECK(bytes.size() < z);
    }
}
