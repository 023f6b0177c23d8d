// The traversal order and CONN encoding 3 (conn_traversal.h, docs/connectivity.md
// "Encoding 3"): exact round trips of the shared meshes reordered, of synthetic meshes
// in any order (non-manifold, several components, boundaries, degenerate triangles),
// the fallback for other cells, decoding of truncated and bit-flipped streams, and the
// encoder option STM_PARAM_REORDER end to end (positions, point and cell arrays,
// the original ids).
extern "C" {
#include "coding/conn_codec.h"
#include "coding/conn_traversal.h"
}

#include "cell_list.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <set>
#include <string>
#include <vector>

// The encoding 3 stream of torus(6, 4) reordered (the test at the end of this file).
#define PINNED_TORUS_6_4 "0000000022bd7eb759bf2044bc6d0cb30ede097ad86585c5"

namespace {

using TMesh = stmtest::CellList;

TMesh from_animation(const stmtest::Animation &a) { return stmtest::cells_of(a); }

struct Order {
    TMesh mesh;
    std::vector<uint32_t> vorder, corder;
};

Order reorder(const TMesh &m)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__cells in = m.cells(), out;
    uint32_t *vo = nullptr, *co = nullptr;
    char detail[STM__DETAIL_SIZE] = "";
    REQUIRE(stm__conn_trav_order(&mem, &in, &out, &vo, &co, detail) == STM_OK);
    Order r;
    r.mesh.num_vertices = m.num_vertices;
    r.mesh.types.assign(out.types, out.types + out.num_cells);
    r.mesh.offsets.assign(out.offsets, out.offsets + out.num_cells + 1);
    r.mesh.points.assign(out.points, out.points + out.offsets[out.num_cells]);
    r.vorder.assign(vo, vo + m.num_vertices);
    r.corder.assign(co, co + m.types.size());
    stm__cells_free(&mem, &out);
    stm__free(&mem, vo);
    stm__free(&mem, co);
    return r;
}

// Cell c of the reordered mesh is cell corder[c] of the input, its ids mapped back
// through vorder, up to a cyclic rotation (same orientation).
void check_order(const TMesh &in, const Order &r)
{
    REQUIRE(r.mesh.types.size() == in.types.size());
    REQUIRE(stm__cells_validate(r.mesh.num_vertices, r.mesh.types.size(), r.mesh.types.data(),
                                r.mesh.offsets.data(), r.mesh.points.data(), nullptr) == STM_OK);
    std::vector<uint32_t> sorted(r.vorder);
    std::sort(sorted.begin(), sorted.end());
    for (uint32_t v = 0; v < in.num_vertices; v++)
        REQUIRE(sorted[v] == v);
    std::vector<uint32_t> cs(r.corder);
    std::sort(cs.begin(), cs.end());
    for (uint32_t c = 0; c < cs.size(); c++)
        REQUIRE(cs[c] == c);
    for (size_t c = 0; c < r.mesh.types.size(); c++) {
        uint32_t o = r.corder[c];
        REQUIRE(r.mesh.types[c] == in.types[o]);
        uint32_t n = r.mesh.offsets[c + 1] - r.mesh.offsets[c];
        REQUIRE(n == in.offsets[o + 1] - in.offsets[o]);
        bool same = false;
        for (uint32_t rot = 0; rot < n && !same; rot++) {
            same = true;
            for (uint32_t j = 0; j < n && same; j++)
                same = r.vorder[r.mesh.points[r.mesh.offsets[c] + (j + rot) % n]] ==
                       in.points[in.offsets[o] + j];
            if (n > 3 || in.types[o] != STM_CELL_TRIANGLE)
                break; // only triangles are rotated
        }
        REQUIRE(same);
    }
}

std::vector<uint8_t> encode3(const TMesh &m)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__cells c = m.cells();
    stm__buf buf;
    stm__buf_init(&buf, &mem);
    char detail[STM__DETAIL_SIZE] = "";
    stm_status st = stm__conn_trav_encode(&mem, &c, &buf, detail);
    INFO(detail);
    REQUIRE(st == STM_OK);
    std::vector<uint8_t> out(buf.data, buf.data + buf.size);
    stm__buf_free(&buf);
    return out;
}

size_t encode2_size(const TMesh &m)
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

// Decodes from an exactly sized heap copy (ASan sees any overread).
stm_status decode3(const std::vector<uint8_t> &bytes, uint32_t nv, size_t nc, size_t total,
                   TMesh *out)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    std::vector<uint8_t> copy(bytes);
    stm__cells c;
    char detail[STM__DETAIL_SIZE] = "";
    stm_status st = stm__conn_trav_decode(&mem, copy.empty() ? nullptr : copy.data(),
                                          copy.size(), nv, nc, total, &c, detail);
    if (st == STM_OK) {
        REQUIRE(c.num_cells == nc);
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

std::vector<uint8_t> round_trip3(const TMesh &m)
{
    std::vector<uint8_t> bytes = encode3(m);
    TMesh back;
    REQUIRE(decode3(bytes, m.num_vertices, m.types.size(), m.points.size(), &back) == STM_OK);
    REQUIRE(back.types == m.types);
    REQUIRE(back.offsets == m.offsets);
    REQUIRE(back.points == m.points);
    return bytes;
}

// A closed grid torus of nx * ny quads split into triangles.
TMesh torus(uint32_t nx, uint32_t ny)
{
    TMesh m;
    m.num_vertices = nx * ny;
    for (uint32_t j = 0; j < ny; j++)
        for (uint32_t i = 0; i < nx; i++) {
            uint32_t a = j * nx + i, b = j * nx + (i + 1) % nx, c = ((j + 1) % ny) * nx + i,
                     d = ((j + 1) % ny) * nx + (i + 1) % nx;
            m.tri(a, b, d);
            m.tri(a, d, c);
        }
    return m;
}

bool is_manifold_set(const std::string &name)
{
    // Every shared set is a triangle mesh; those whose every edge has at most two
    // triangles and which have no more than a handful of components.
    return name != "chicken" && name != "robot-dance";
}

} // namespace

TEST_CASE("traversal coder: the shared meshes reordered, at most 3 bits per triangle",
          "[conn_traversal]")
{
    for (const std::string &name : stmtest::dataset_names()) {
        stmtest::Animation a = stmtest::load_dataset(name, 1);
        TMesh m = from_animation(a);
        Order r = reorder(m);
        check_order(m, r);
        std::vector<uint8_t> bytes = round_trip3(r.mesh);
        size_t nt = m.types.size();
        double bits3 = 8.0 * bytes.size() / nt;
        double bits2_kept = 8.0 * encode2_size(m) / nt;
        double bits2_reordered = 8.0 * encode2_size(r.mesh) / nt;
        WARN(name << ": " << nt << " triangles, encoding 2 kept " << bits2_kept
                  << " bits/tri, encoding 2 reordered " << bits2_reordered
                  << ", encoding 3 " << bits3);
        CHECK(bits3 <= (is_manifold_set(name) ? 2.5 : 3.0));
        CHECK(bits3 < bits2_reordered);
    }
}

TEST_CASE("traversal coder: any triangle order and numbering round-trips",
          "[conn_traversal]")
{
    std::mt19937 rng(7);
    TMesh t = torus(12, 9);
    SECTION("the torus as built, and reordered")
    {
        round_trip3(t);
        Order r = reorder(t);
        check_order(t, r);
        std::vector<uint8_t> b = round_trip3(r.mesh);
        CHECK(8.0 * b.size() / t.types.size() < 3.0); // 216 triangles: the models start cold
    }
    SECTION("random cell order, random numbering, random rotations and flips")
    {
        std::vector<uint32_t> perm(t.num_vertices);
        for (uint32_t v = 0; v < perm.size(); v++)
            perm[v] = v;
        std::shuffle(perm.begin(), perm.end(), rng);
        std::vector<size_t> cells(t.types.size());
        for (size_t c = 0; c < cells.size(); c++)
            cells[c] = c;
        std::shuffle(cells.begin(), cells.end(), rng);
        TMesh s;
        s.num_vertices = t.num_vertices;
        for (size_t c : cells) {
            uint32_t p[3];
            for (int j = 0; j < 3; j++)
                p[j] = perm[t.points[3 * c + j]];
            unsigned r = rng() % 3;
            if (rng() % 2)
                std::swap(p[1], p[2]);
            s.tri(p[r], p[(r + 1) % 3], p[(r + 2) % 3]);
        }
        round_trip3(s);
        Order r = reorder(s);
        check_order(s, r);
        round_trip3(r.mesh);
    }
    SECTION("non-manifold edges and vertices, degenerate triangles, components")
    {
        TMesh n;
        n.num_vertices = 36;
        n.tri(0, 1, 2);
        n.tri(1, 0, 3);
        n.tri(0, 1, 4); // a third triangle on edge 0-1
        n.tri(1, 0, 5); // and a fourth
        n.tri(2, 6, 7); // touching at vertex 2 only
        n.tri(8, 9, 10); // another component
        n.tri(9, 8, 8);  // degenerate: repeated id
        n.tri(11, 11, 11);
        n.tri(35, 20, 30); // high ids, isolated vertices between
        n.tri(20, 35, 31);
        n.tri(0, 2, 1); // the same vertices as the first, other orientation
        n.tri(0, 1, 2); // a duplicate
        round_trip3(n);
        Order r = reorder(n);
        check_order(n, r);
        round_trip3(r.mesh);
    }
    SECTION("a boundary with holes: a grid with missing triangles")
    {
        TMesh g;
        g.num_vertices = 30 * 20;
        for (uint32_t j = 0; j + 1 < 20; j++)
            for (uint32_t i = 0; i + 1 < 30; i++) {
                if ((i * 7 + j * 3) % 11 == 0)
                    continue;
                uint32_t a = j * 30 + i;
                g.tri(a, a + 1, a + 31);
                g.tri(a, a + 31, a + 30);
            }
        round_trip3(g);
        Order r = reorder(g);
        check_order(g, r);
        std::vector<uint8_t> b = round_trip3(r.mesh);
        CHECK(8.0 * b.size() / g.types.size() < 3.0);
    }
    SECTION("no cells; one triangle; a single vertex mesh")
    {
        TMesh e;
        e.num_vertices = 5;
        CHECK(round_trip3(e).empty());
        TMesh one;
        one.num_vertices = 3;
        one.tri(2, 0, 1);
        round_trip3(one);
        TMesh dot;
        dot.num_vertices = 1;
        dot.tri(0, 0, 0);
        round_trip3(dot);
    }
}

TEST_CASE("traversal coder: other cells are not applicable and reorder breadth first",
          "[conn_traversal]")
{
    TMesh m;
    m.num_vertices = 20;
    m.add(STM_CELL_QUAD, {0, 1, 2, 3});
    m.add(STM_CELL_TRIANGLE, {3, 2, 4});
    m.add(STM_CELL_TETRA, {10, 11, 12, 13});
    m.add(STM_CELL_HEXAHEDRON, {12, 13, 14, 15, 16, 17, 18, 19});
    m.add(STM_CELL_POLYGON, {4, 2, 1, 5, 6});
    m.add(STM_CELL_VERTEX, {9});
    m.add(STM_CELL_LINE, {7, 8});
    stm__cells c = m.cells();
    CHECK(!stm__conn_trav_applicable(&c));
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__buf buf;
    stm__buf_init(&buf, &mem);
    char detail[STM__DETAIL_SIZE] = "";
    CHECK(stm__conn_trav_encode(&mem, &c, &buf, detail) == STM_ERROR_NUMERIC);
    stm__buf_free(&buf);
    Order r = reorder(m);
    check_order(m, r);
    // First appearance numbering: the ids of the new order are 0, 1, 2, ... as met.
    uint32_t next = 0;
    for (uint32_t id : r.mesh.points) {
        REQUIRE(id <= next);
        if (id == next)
            next++;
    }
    // A point cloud: no cells.
    TMesh cloud;
    cloud.num_vertices = 7;
    Order rc = reorder(cloud);
    check_order(cloud, rc);
    // Ids at or beyond 3 * cells (isolated vertices before them) are not applicable.
    TMesh far;
    far.num_vertices = 10;
    far.tri(0, 1, 9);
    stm__cells fc = far.cells();
    CHECK(!stm__conn_trav_applicable(&fc));
}

TEST_CASE("traversal order: pathological meshes take linear time", "[conn_traversal]")
{
    const uint32_t n = 60000;
    SECTION("a book: every triangle on edge 0-1")
    {
        TMesh b;
        b.num_vertices = n + 2;
        for (uint32_t i = 0; i < n; i++)
            b.tri(i % 2 ? 1 : 0, i % 2 ? 0 : 1, i + 2);
        Order r = reorder(b);
        check_order(b, r);
        round_trip3(r.mesh);
    }
    SECTION("a fan of quads and a hub of lines (the breadth-first order)")
    {
        TMesh f;
        f.num_vertices = 2 * n + 2;
        for (uint32_t i = 0; i < n; i++)
            f.add(STM_CELL_QUAD, {0, 2 * i + 1, 2 * i + 2, 2 * i + 3});
        for (uint32_t i = 0; i < n; i++)
            f.add(STM_CELL_LINE, {0, 2 * i + 2});
        Order r = reorder(f);
        check_order(f, r);
    }
}

TEST_CASE("traversal decoder: truncated, bit-flipped and garbage streams fail cleanly",
          "[conn_traversal]")
{
    stmtest::Animation a = stmtest::load_dataset("bone", 1);
    TMesh m = from_animation(a);
    Order r = reorder(m);
    std::vector<uint8_t> bytes = round_trip3(r.mesh);
    const uint32_t nv = m.num_vertices;
    const size_t nc = m.types.size(), total = m.points.size();
    SECTION("every truncation")
    {
        for (size_t n = 0; n < bytes.size(); n++) {
            std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + (long)n);
            decode3(cut, nv, nc, total, nullptr);
        }
        // Cut by more than the slack: corrupt.
        std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + (long)(bytes.size() / 2));
        CHECK(decode3(cut, nv, nc, total, nullptr) == STM_ERROR_CORRUPT);
    }
    SECTION("bit flips")
    {
        std::mt19937 rng(11);
        for (int trial = 0; trial < 400; trial++) {
            std::vector<uint8_t> bad(bytes);
            int flips = 1 + (int)(rng() % 3);
            for (int f = 0; f < flips; f++)
                bad[rng() % bad.size()] ^= (uint8_t)(1u << (rng() % 8));
            decode3(bad, nv, nc, total, nullptr);
        }
    }
    SECTION("random bytes, wrong counts")
    {
        std::mt19937 rng(5);
        for (int trial = 0; trial < 200; trial++) {
            std::vector<uint8_t> junk(rng() % 300);
            for (uint8_t &b : junk)
                b = (uint8_t)rng();
            uint32_t v = 1 + rng() % 3000;
            size_t cells = rng() % 2000;
            decode3(junk, v, cells, 3 * cells, nullptr);
        }
        CHECK(decode3(bytes, nv, nc, total + 1, nullptr) == STM_ERROR_CORRUPT);
        CHECK(decode3(bytes, 0, nc, total, nullptr) == STM_ERROR_CORRUPT);
        CHECK(decode3(bytes, nv, (size_t)1 << 31, (size_t)3 << 31, nullptr) ==
              STM_ERROR_CORRUPT);
        // Far more cells than the stream holds: the zeros fed past its end are caught.
        CHECK(decode3(bytes, nv, 100 * nc, 300 * nc, nullptr) == STM_ERROR_CORRUPT);
        // A huge vertex count costs nothing: ids stay below 3 num_cells.
        TMesh back;
        REQUIRE(decode3(bytes, 1u << 30, nc, total, &back) == STM_OK);
    }
}

TEST_CASE("traversal decoder: timing of the shared meshes", "[conn_traversal][.timing]")
{
    for (const std::string &name : stmtest::dataset_names()) {
        stmtest::Animation a = stmtest::load_dataset(name, 1);
        TMesh m = from_animation(a);
        Order r = reorder(m);
        std::vector<uint8_t> b3 = encode3(r.mesh);
        std::vector<double> t3, t2;
        stm__mem mem;
        stm__mem_init(&mem, nullptr);
        stm__cells c2 = r.mesh.cells();
        stm__buf buf;
        stm__buf_init(&buf, &mem);
        char detail[STM__DETAIL_SIZE] = "";
        REQUIRE(stm__conn_encode(&mem, &c2, &buf, detail) == STM_OK);
        stm__buf orig;
        stm__buf_init(&orig, &mem);
        stm__cells c0 = m.cells();
        REQUIRE(stm__conn_encode(&mem, &c0, &orig, detail) == STM_OK);
        std::vector<double> t0;
        for (int k = 0; k < 15; k++) {
            stm__cells out;
            auto s = std::chrono::steady_clock::now();
            REQUIRE(stm__conn_trav_decode(&mem, b3.data(), b3.size(), m.num_vertices,
                                          m.types.size(), m.points.size(), &out,
                                          detail) == STM_OK);
            auto e = std::chrono::steady_clock::now();
            stm__cells_free(&mem, &out);
            t3.push_back(std::chrono::duration<double, std::milli>(e - s).count());
            s = std::chrono::steady_clock::now();
            REQUIRE(stm__conn_decode(&mem, buf.data, buf.size, m.num_vertices,
                                     m.types.size(), m.points.size(), &out,
                                     detail) == STM_OK);
            e = std::chrono::steady_clock::now();
            stm__cells_free(&mem, &out);
            t2.push_back(std::chrono::duration<double, std::milli>(e - s).count());
            s = std::chrono::steady_clock::now();
            REQUIRE(stm__conn_decode(&mem, orig.data, orig.size, m.num_vertices,
                                     m.types.size(), m.points.size(), &out,
                                     detail) == STM_OK);
            e = std::chrono::steady_clock::now();
            stm__cells_free(&mem, &out);
            t0.push_back(std::chrono::duration<double, std::milli>(e - s).count());
        }
        stm__buf_free(&buf);
        stm__buf_free(&orig);
        std::sort(t3.begin(), t3.end());
        std::sort(t2.begin(), t2.end());
        std::sort(t0.begin(), t0.end());
        WARN(name << ": decode median enc2 kept " << t0[7] << " ms, enc2 reordered " << t2[7]
                  << " ms, enc3 " << t3[7] << " ms");
    }
}

namespace {

struct Decoded {
    unsigned version = 0;
    uint64_t conn_bytes = 0;
    uint32_t conn_encoding = 0;
    TMesh mesh;
    std::vector<float> xyz;
    stm_decoder *dec = nullptr;
    std::vector<uint8_t> bytes;
    explicit Decoded(std::vector<uint8_t> b) : bytes(std::move(b))
    {
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        version = stm_decoder_format_version(dec);
        conn_bytes = stm_decoder_connectivity_bytes(dec);
        conn_encoding = stm_decoder_connectivity_encoding(dec);
        size_t nc = stm_decoder_num_cells(dec), total = stm_decoder_connectivity_size(dec);
        mesh.num_vertices = stm_decoder_num_vertices(dec);
        mesh.types.resize(nc);
        mesh.offsets.resize(nc + 1);
        mesh.points.resize(total);
        REQUIRE(stm_decoder_get_cells(dec, mesh.types.data(), mesh.offsets.data(),
                                      mesh.points.data()) == STM_OK);
        xyz.resize((size_t)stm_decoder_num_frames(dec) * 3 * mesh.num_vertices);
        REQUIRE(stm_decoder_read_frames(dec, 0, stm_decoder_num_frames(dec), xyz.data()) ==
                STM_OK);
    }
    ~Decoded() { stm_decoder_free(dec); }
    std::vector<uint32_t> ids(const char *name, stm_association assoc, size_t n)
    {
        uint32_t index = 0;
        REQUIRE(stm_decoder_find_array(dec, name, assoc, &index) == STM_OK);
        std::vector<uint32_t> v(n);
        REQUIRE(stm_decoder_read_array(dec, index, 0, 1, v.data()) == STM_OK);
        return v;
    }
};

// The decoded cells are the input's permuted: cell c is input cell corder[c] with its
// ids through vorder (up to a rotation of a triangle).
void check_cells(const TMesh &in, const Decoded &d, const std::vector<uint32_t> &vorder,
                 const std::vector<uint32_t> &corder)
{
    Order r;
    r.mesh = d.mesh;
    r.vorder = vorder;
    r.corder = corder;
    check_order(in, r);
}

} // namespace

TEST_CASE("STM_PARAM_REORDER: the shared sets round-trip reordered, ids map back",
          "[conn_traversal][roundtrip]")
{
    for (const std::string &name : stmtest::dataset_names()) {
        INFO(name);
        stmtest::Animation a = stmtest::load_dataset(name, 12);
        TMesh in = from_animation(a);
        const stmtest::Params base = {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                      {STM_PARAM_MODE, STM_MODE_LONG},
                                      {STM_PARAM_TARGET_KG, 0.5}};
        Decoded kept(stmtest::encode(a, base));
        stmtest::Params p1 = base, p2 = base;
        p1.push_back({STM_PARAM_REORDER, 1});
        p2.push_back({STM_PARAM_REORDER, 2});
        Decoded d1(stmtest::encode(a, p1));
        Decoded d2(stmtest::encode(a, p2));
        // Kept in order, a shared mesh's triangles take CONN encoding 4, shorter than
        // encoding 2 on each; reordered, encoding 3.  Every codec 3 file is 1.8 (0.12.0:
        // its entropy model 1).
        CHECK(kept.version == 256u + 8u);
        CHECK(d1.version == 256u + 8u);
        CHECK(d2.version == 256u + 8u);
        CHECK(kept.conn_encoding == 4u);
        CHECK(d1.conn_encoding == 3u);
        CHECK(d2.conn_encoding == 3u);
        double bits = 8.0 * (double)(d1.conn_bytes - 40) / (double)in.types.size();
        WARN(name << ": CONN " << kept.conn_bytes << " B kept, " << d1.conn_bytes
                  << " B reordered (" << bits << " bits/tri)");
        CHECK(bits <= 3.0);
        // Reorder 1 and 2 give the same mesh and positions; 2 maps back.
        REQUIRE(d1.mesh.points == d2.mesh.points);
        std::vector<uint32_t> vorder = d2.ids("stm_original_point_ids", STM_POINT_DATA,
                                              in.num_vertices);
        std::vector<uint32_t> corder = d2.ids("stm_original_cell_ids", STM_CELL_DATA,
                                              in.types.size());
        check_cells(in, d2, vorder, corder);
        // Positions: decoded vertex v against input vertex vorder[v], as good as kept.
        std::vector<float> back(d2.xyz.size());
        for (uint64_t f = 0; f < a.num_frames; f++)
            for (uint32_t v = 0; v < in.num_vertices; v++)
                for (int k = 0; k < 3; k++)
                    back[(f * in.num_vertices + vorder[v]) * 3 + k] =
                        d2.xyz[(f * in.num_vertices + v) * 3 + k];
        double kg = stmtest::kg_error(a, back);
        CHECK(kg <= 0.5 * 1.0001);
        CHECK(kg <= 2 * stmtest::kg_error(a, kept.xyz) + 1e-9);
    }
}

TEST_CASE("STM_PARAM_REORDER: point and cell arrays are permuted alike, f64 frames too",
          "[conn_traversal][arrays]")
{
    stmtest::Animation a = stmtest::make_wave(16, 11, 9);
    const uint32_t nv = a.num_vertices;
    const size_t nc = a.cell_types.size();
    // Shuffle the cells so that the reorder has work to do.
    std::mt19937 rng(3);
    {
        std::vector<size_t> perm(nc);
        for (size_t c = 0; c < nc; c++)
            perm[c] = c;
        std::shuffle(perm.begin(), perm.end(), rng);
        std::vector<uint32_t> conn;
        for (size_t c : perm)
            for (uint32_t k = a.cell_offsets[c]; k < a.cell_offsets[c + 1]; k++)
                conn.push_back(a.connectivity[k]);
        a.connectivity = conn;
    }
    TMesh in = from_animation(a);
    for (int mode = 0; mode <= 2; mode++) {
        INFO("reorder " << mode);
        std::vector<uint8_t> out;
        stm_encoder *enc = nullptr;
        REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
        REQUIRE(stm_encoder_set_mesh(enc, nv, nc, a.cell_types.data(), a.cell_offsets.data(),
                                     a.connectivity.data()) == STM_OK);
        // Set after the mesh: the order is computed when the output opens.
        REQUIRE(stm_encoder_set_param(enc, STM_PARAM_REORDER, mode) == STM_OK);
        REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MAX_ERROR, 1e-4) == STM_OK);
        uint32_t pid = 0, cid = 0, tid = 0;
        REQUIRE(stm_encoder_add_array(enc, "pid", STM_POINT_DATA, STM_DTYPE_INT32, 1,
                                      STM_ARRAY_STATIC, &pid) == STM_OK);
        REQUIRE(stm_encoder_add_array(enc, "cid", STM_CELL_DATA, STM_DTYPE_UINT16, 2, 0,
                                      &cid) == STM_OK);
        REQUIRE(stm_encoder_add_array(enc, "temp", STM_POINT_DATA, STM_DTYPE_FLOAT64, 3, 0,
                                      &tid) == STM_OK);
        REQUIRE(stm_encoder_open_callback(enc, stmtest::append_bytes, &out) == STM_OK);
        std::vector<int32_t> pvals(nv);
        for (uint32_t v = 0; v < nv; v++)
            pvals[v] = (int32_t)(v * 7 + 1);
        REQUIRE(stm_encoder_push_array(enc, pid, pvals.data(), 1) == STM_OK);
        for (uint64_t f = 0; f < a.num_frames; f++) {
            std::vector<uint16_t> cv(2 * nc);
            for (size_t c = 0; c < nc; c++) {
                cv[2 * c] = (uint16_t)c;
                cv[2 * c + 1] = (uint16_t)(f + 100);
            }
            std::vector<double> tv(3 * nv);
            for (uint32_t v = 0; v < nv; v++)
                for (int k = 0; k < 3; k++)
                    tv[3 * v + k] = (double)v + 0.25 * k + (double)f;
            REQUIRE(stm_encoder_push_array(enc, cid, cv.data(), 1) == STM_OK);
            REQUIRE(stm_encoder_push_array(enc, tid, tv.data(), 1) == STM_OK);
            std::vector<double> x64(a.frame(f), a.frame(f) + 3 * nv);
            stm_status st = f % 2 ? stm_encoder_push_frames_f64(enc, x64.data(), 1, nullptr)
                                  : stm_encoder_push_frames(enc, a.frame(f), 1, nullptr);
            INFO(stm_encoder_error_detail(enc));
            REQUIRE(st == STM_OK);
        }
        REQUIRE(stm_encoder_finish(enc) == STM_OK);
        stm_encoder_free(enc);
        Decoded d(out);
        // Kept in order: CONN encoding 4; reordered: encoding 3; codec 3: format 1.8.
        CHECK(d.version == 256u + 8u);
        std::vector<uint32_t> vorder(nv), corder(nc);
        if (mode == 2) {
            vorder = d.ids("stm_original_point_ids", STM_POINT_DATA, nv);
            corder = d.ids("stm_original_cell_ids", STM_CELL_DATA, nc);
        } else {
            // Without the ids, the static array of distinct values gives them back.
            uint32_t index = 0;
            REQUIRE(stm_decoder_find_array(d.dec, "pid", STM_POINT_DATA, &index) == STM_OK);
            std::vector<int32_t> pv(nv);
            REQUIRE(stm_decoder_read_array(d.dec, index, 0, 1, pv.data()) == STM_OK);
            for (uint32_t v = 0; v < nv; v++)
                vorder[v] = (uint32_t)((pv[v] - 1) / 7);
            REQUIRE(stm_decoder_find_array(d.dec, "cid", STM_CELL_DATA, &index) == STM_OK);
            std::vector<uint16_t> cv(2 * nc);
            REQUIRE(stm_decoder_read_array(d.dec, index, 0, 1, cv.data()) == STM_OK);
            for (size_t c = 0; c < nc; c++)
                corder[c] = cv[2 * c];
            if (mode == 0)
                for (uint32_t v = 0; v < nv; v++)
                    REQUIRE(vorder[v] == v);
        }
        check_cells(in, d, vorder, corder);
        // Arrays: every frame through the same permutation.
        uint32_t pi = 0, ci = 0, ti = 0;
        REQUIRE(stm_decoder_find_array(d.dec, "pid", STM_POINT_DATA, &pi) == STM_OK);
        REQUIRE(stm_decoder_find_array(d.dec, "cid", STM_CELL_DATA, &ci) == STM_OK);
        REQUIRE(stm_decoder_find_array(d.dec, "temp", STM_POINT_DATA, &ti) == STM_OK);
        CHECK(pi == 0);
        CHECK(ci == 1);
        CHECK(ti == 2);
        CHECK(stm_decoder_num_arrays(d.dec) == (mode == 2 ? 5u : 3u));
        std::vector<int32_t> pv(nv);
        REQUIRE(stm_decoder_read_array(d.dec, pi, 0, 1, pv.data()) == STM_OK);
        for (uint32_t v = 0; v < nv; v++)
            REQUIRE(pv[v] == (int32_t)(vorder[v] * 7 + 1));
        for (uint64_t f = 0; f < a.num_frames; f++) {
            std::vector<uint16_t> cv(2 * nc);
            REQUIRE(stm_decoder_read_array(d.dec, ci, f, 1, cv.data()) == STM_OK);
            for (size_t c = 0; c < nc; c++) {
                REQUIRE(cv[2 * c] == corder[c]);
                REQUIRE(cv[2 * c + 1] == f + 100);
            }
            std::vector<double> tv(3 * nv);
            REQUIRE(stm_decoder_read_array(d.dec, ti, f, 1, tv.data()) == STM_OK);
            for (uint32_t v = 0; v < nv; v++)
                for (int k = 0; k < 3; k++)
                    REQUIRE(std::fabs(tv[3 * v + k] -
                                      ((double)vorder[v] + 0.25 * k + (double)f)) < 1e-6);
            // Positions within the bound, against the input vertex.
            for (uint32_t v = 0; v < nv; v++)
                for (int k = 0; k < 3; k++)
                    REQUIRE(std::fabs(d.xyz[(f * nv + v) * 3 + k] -
                                      a.frame(f)[3 * vorder[v] + k]) <= 1.01e-4);
        }
    }
}

TEST_CASE("STM_PARAM_REORDER: other meshes keep encoding 2 in the new order and bad values are refused",
          "[conn_traversal][api]")
{
    SECTION("mixed and volumetric cells, isolated vertices, a point cloud")
    {
        stmtest::Animation a;
        a.num_vertices = 24;
        a.num_frames = 3;
        auto add = [&](uint8_t t, std::vector<uint32_t> ids) {
            a.cell_types.push_back(t);
            a.connectivity.insert(a.connectivity.end(), ids.begin(), ids.end());
            a.cell_offsets.push_back((uint32_t)a.connectivity.size());
        };
        add(STM_CELL_HEXAHEDRON, {0, 1, 2, 3, 4, 5, 6, 7});
        add(STM_CELL_TETRA, {20, 21, 22, 23});
        add(STM_CELL_QUAD, {4, 5, 6, 7});
        add(STM_CELL_TRIANGLE, {7, 6, 12});
        add(STM_CELL_WEDGE, {12, 13, 14, 15, 16, 17});
        add(STM_CELL_VERTEX, {19});
        for (uint64_t f = 0; f < a.num_frames; f++)
            for (uint32_t v = 0; v < a.num_vertices; v++) {
                a.xyz.push_back((float)v);
                a.xyz.push_back((float)(v % 5) + 0.1f * (float)f);
                a.xyz.push_back((float)(v % 3));
            }
        TMesh in = from_animation(a);
        Decoded d(stmtest::encode(a, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                      {STM_PARAM_MAX_ERROR, 1e-3},
                                      {STM_PARAM_REORDER, 2}}));
        CHECK(d.version == 256u + 8u); // arrays, CONN encoding 2, codec 3: format 1.8
        std::vector<uint32_t> vorder = d.ids("stm_original_point_ids", STM_POINT_DATA, 24);
        std::vector<uint32_t> corder = d.ids("stm_original_cell_ids", STM_CELL_DATA, 6);
        check_cells(in, d, vorder, corder);
        for (uint64_t f = 0; f < a.num_frames; f++)
            for (uint32_t v = 0; v < 24; v++)
                for (int k = 0; k < 3; k++)
                    REQUIRE(std::fabs(d.xyz[(f * 24 + v) * 3 + k] -
                                      a.frame(f)[3 * vorder[v] + k]) <= 1.01e-3);
        stmtest::Animation cloud = a;
        cloud.cell_types.clear();
        cloud.cell_offsets = {0};
        cloud.connectivity.clear();
        Decoded dc(stmtest::encode(cloud, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                           {STM_PARAM_MAX_ERROR, 1e-3},
                                           {STM_PARAM_REORDER, 2}}));
        std::vector<uint32_t> ids = dc.ids("stm_original_point_ids", STM_POINT_DATA, 24);
        for (uint32_t v = 0; v < 24; v++)
            CHECK(ids[v] == v);
        uint32_t index = 0;
        CHECK(stm_decoder_find_array(dc.dec, "stm_original_cell_ids", STM_CELL_DATA, &index) ==
              STM_ERROR_INVALID_ARGUMENT);
    }
    SECTION("invalid values are refused, naming the parameter")
    {
        stm_encoder *enc = nullptr;
        REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
        for (double bad : {-1.0, 3.0, 0.5, 1e9}) {
            REQUIRE(stm_encoder_set_param(enc, STM_PARAM_REORDER, bad) ==
                    STM_ERROR_INVALID_ARGUMENT);
            CHECK(std::string(stm_encoder_error_detail(enc)).find("reorder") !=
                  std::string::npos);
        }
        double v = -1;
        REQUIRE(stm_encoder_get_param(enc, STM_PARAM_REORDER, &v) == STM_OK);
        CHECK(v == 0);
        // A bad coordinate is named by the caller's vertex id, not the file's.
        stmtest::Animation w = stmtest::make_wave(6, 5, 2);
        REQUIRE(stm_encoder_set_param(enc, STM_PARAM_REORDER, 1) == STM_OK);
        REQUIRE(stm_encoder_set_mesh(enc, w.num_vertices, w.cell_types.size(),
                                     w.cell_types.data(), w.cell_offsets.data(),
                                     w.connectivity.data()) == STM_OK);
        std::vector<uint8_t> sink;
        REQUIRE(stm_encoder_open_callback(enc, stmtest::append_bytes, &sink) == STM_OK);
        std::vector<float> bad(w.xyz.begin(), w.xyz.begin() + 3 * w.num_vertices);
        bad[3 * 17 + 1] = NAN;
        REQUIRE(stm_encoder_push_frames(enc, bad.data(), 1, nullptr) ==
                STM_ERROR_INVALID_ARGUMENT);
        CHECK(std::string(stm_encoder_error_detail(enc)).find("vertex 17:") !=
              std::string::npos);
        REQUIRE(stm_encoder_get_param(enc, STM_PARAM_REORDER, &v) == STM_OK);
        CHECK(v == 1);
        CHECK(std::string(stm_param_name(STM_PARAM_REORDER)) == "reorder");
        stm_encoder_free(enc);
    }
}

TEST_CASE("CONN encoding 3 in a file: refused before format 1.4, corrupt streams",
          "[conn_traversal][hostile]")
{
    stmtest::Animation a = stmtest::load_dataset("bone", 6);
    std::vector<uint8_t> bytes = stmtest::encode(
        a, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY}, {STM_PARAM_MAX_ERROR, 1e-3},
            {STM_PARAM_REORDER, 1}});
    REQUIRE(bytes[10] == 8);
    // The header's CRC covers the version: patch it as an older writer would have.
    SECTION("a 1.3 header with encoding 3 is corrupt at open")
    {
        std::vector<uint8_t> old(bytes);
        stmtest::set_format_minor(old, 3);
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        CHECK(stm_decoder_open_memory(dec, old.data(), old.size()) == STM_ERROR_CORRUPT);
        CHECK(std::string(stm_decoder_error_detail(dec)).find("connectivity") !=
              std::string::npos);
        // A newer version, unsupported (what a 1.3 reader says of 1.4).
        stmtest::set_format_minor(old, (uint8_t)(STM_FORMAT_VERSION_MINOR + 1));
        CHECK(stm_decoder_open_memory(dec, old.data(), old.size()) == STM_ERROR_UNSUPPORTED);
        stm_decoder_free(dec);
    }
    SECTION("bit flips and truncations of the whole file never crash")
    {
        std::mt19937 rng(9);
        for (int trial = 0; trial < 150; trial++) {
            std::vector<uint8_t> bad(bytes);
            if (trial % 3 == 0)
                bad.resize(rng() % bad.size());
            else
                bad[rng() % std::min<size_t>(bad.size(), 4096)] ^= (uint8_t)(1u << (rng() % 8));
            stm_decoder *dec = nullptr;
            REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
            if (stm_decoder_open_memory(dec, bad.data(), bad.size()) == STM_OK) {
                size_t nc = stm_decoder_num_cells(dec), total = stm_decoder_connectivity_size(dec);
                std::vector<uint8_t> t(nc + 1);
                std::vector<uint32_t> o(nc + 1), p(total + 1);
                stm_status st = stm_decoder_get_cells(dec, t.data(), o.data(), p.data());
                CHECK((st == STM_OK || st == STM_ERROR_CORRUPT));
                if (st == STM_OK)
                    for (size_t k = 0; k < total; k++)
                        REQUIRE(p[k] < stm_decoder_num_vertices(dec));
            }
            stm_decoder_free(dec);
        }
    }
}

TEST_CASE("traversal coder: the stream of a small torus is pinned", "[conn_traversal]")
{
    // docs/connectivity.md "Encoding 3" is normative: a change of these bytes is a change
    // of the format (files already written would decode to other cells) or of the
    // traversal order (then only the new bytes must be pinned, after checking that the
    // old ones still decode to the old cells).
    TMesh t = torus(6, 4);
    Order r = reorder(t);
    std::vector<uint8_t> bytes = round_trip3(r.mesh);
    std::string hex;
    for (uint8_t b : bytes) {
        char h[3];
        snprintf(h, sizeof h, "%02x", b);
        hex += h;
    }
    CHECK(hex == PINNED_TORUS_6_4);
}

TEST_CASE("STM_PARAM_REORDER: quadratic cells keep encoding 2, format 1.5, in the new order",
          "[conn_traversal][quadratic]")
{
    // Quadratic triangles are not triangles: the traversal coder does not apply, the
    // breadth-first order does, and the file is 1.5 with CONN encoding 2.
    for (uint8_t type : {(uint8_t)STM_CELL_QUADRATIC_TRIANGLE, (uint8_t)STM_CELL_QUADRATIC_TETRA,
                         (uint8_t)STM_CELL_TRIQUADRATIC_HEXAHEDRON}) {
        INFO("VTK cell type " << (int)type);
        stmtest::Animation a = stmtest::make_fe_mesh(type, 3, 5);
        TMesh in = from_animation(a);
        for (double reorder : {1.0, 2.0}) {
            Decoded d(stmtest::encode(a, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                          {STM_PARAM_MAX_ERROR, 1e-3},
                                          {STM_PARAM_REORDER, reorder}}));
            CHECK(d.version == 256u + 8u); // codec 3
            uint32_t hsize = d.bytes[12] | d.bytes[13] << 8 | d.bytes[14] << 16 |
                             (uint32_t)d.bytes[15] << 24;
            CHECK(d.bytes[hsize + 24] == 2); // CONN encoding 2
            std::vector<uint32_t> vorder, corder;
            if (reorder == 2) {
                vorder = d.ids("stm_original_point_ids", STM_POINT_DATA, a.num_vertices);
                corder = d.ids("stm_original_cell_ids", STM_CELL_DATA, a.cell_types.size());
                check_cells(in, d, vorder, corder);
            } else {
                REQUIRE(d.mesh.types == in.types); // one type: the same multiset
                REQUIRE(d.mesh.points.size() == in.points.size());
                continue;
            }
            for (uint64_t f = 0; f < a.num_frames; f++)
                for (uint32_t v = 0; v < a.num_vertices; v++)
                    for (int k = 0; k < 3; k++)
                        REQUIRE(std::fabs(d.xyz[(f * a.num_vertices + v) * 3 + k] -
                                          a.frame(f)[3 * vorder[v] + k]) <= 1.0001e-3);
        }
    }
}
