// Cells of every supported VTK type: validation, the edges derived from them, and
// their round trip through a stream.
#include "test_support.hpp"

extern "C" {
#include "mesh.h"
}

#include <catch2/catch.hpp>

#include <algorithm>
#include <random>
#include <set>

using namespace stmtest;

static size_t edges_of(uint32_t nv, const std::vector<uint8_t> &types,
                       const std::vector<uint32_t> &offsets, const std::vector<uint32_t> &pts)
{
    stm__mem mem;
    stm__graph g;
    stm__mem_init(&mem, nullptr);
    REQUIRE(stm__cells_validate(nv, types.size(), types.data(), offsets.data(), pts.data(),
                                nullptr) == STM_OK);
    REQUIRE(stm__graph_build(&mem, &g, nv, types.size(), types.data(), offsets.data(),
                             pts.data()) == STM_OK);
    size_t e = g.num_edges;
    // Adjacency lists are sorted, symmetric and free of self loops.
    for (uint32_t v = 0; v < nv; v++)
        for (size_t i = g.start[v]; i < g.start[v + 1]; i++) {
            REQUIRE(g.adj[i] != v);
            if (i > g.start[v])
                REQUIRE(g.adj[i - 1] < g.adj[i]);
            uint32_t w = g.adj[i];
            bool back = false;
            for (size_t j = g.start[w]; j < g.start[w + 1]; j++)
                back |= g.adj[j] == v;
            REQUIRE(back);
        }
    stm__graph_free(&mem, &g);
    return e;
}

TEST_CASE("each cell type gives its edges", "[mesh]")
{
    CHECK(edges_of(3, {STM_CELL_TRIANGLE}, {0, 3}, {0, 1, 2}) == 3);
    CHECK(edges_of(4, {STM_CELL_TRIANGLE, STM_CELL_TRIANGLE}, {0, 3, 6}, {0, 1, 2, 2, 1, 3}) ==
          5);
    CHECK(edges_of(4, {STM_CELL_QUAD}, {0, 4}, {0, 1, 2, 3}) == 4);
    CHECK(edges_of(5, {STM_CELL_POLYGON}, {0, 5}, {0, 1, 2, 3, 4}) == 5);
    CHECK(edges_of(4, {STM_CELL_TETRA}, {0, 4}, {0, 1, 2, 3}) == 6);
    CHECK(edges_of(8, {STM_CELL_HEXAHEDRON}, {0, 8}, {0, 1, 2, 3, 4, 5, 6, 7}) == 12);
    CHECK(edges_of(6, {STM_CELL_WEDGE}, {0, 6}, {0, 1, 2, 3, 4, 5}) == 9);
    CHECK(edges_of(5, {STM_CELL_PYRAMID}, {0, 5}, {0, 1, 2, 3, 4}) == 8);
    CHECK(edges_of(3, {STM_CELL_LINE, STM_CELL_VERTEX}, {0, 2, 3}, {0, 1, 2}) == 1);
    CHECK(edges_of(4, {STM_CELL_POLY_LINE}, {0, 4}, {0, 1, 2, 3}) == 3);
    // Degenerate cells (repeated points) give no self loops.
    CHECK(edges_of(3, {STM_CELL_TRIANGLE}, {0, 3}, {0, 1, 1}) == 1);
}

TEST_CASE("mixed volume and surface cells round-trip with the animation", "[mesh]")
{
    // Two hexahedra, a tetra and a wedge sharing points, a quad and a polygon.
    Animation a;
    a.num_vertices = 16;
    a.cell_types = {STM_CELL_HEXAHEDRON, STM_CELL_HEXAHEDRON, STM_CELL_TETRA, STM_CELL_WEDGE,
                    STM_CELL_QUAD, STM_CELL_POLYGON};
    a.connectivity = {0, 1, 2, 3, 4, 5, 6, 7, 4, 5, 6, 7, 8, 9, 10, 11, 8, 9, 10, 12,
                      8, 9, 12, 13, 14, 15, 12, 13, 14, 15, 0, 1, 13, 14, 15};
    a.cell_offsets = {0, 8, 16, 20, 26, 30, 35};
    a.num_frames = 40;
    for (uint64_t f = 0; f < a.num_frames; f++)
        for (uint32_t v = 0; v < a.num_vertices; v++) {
            a.xyz.push_back(float(v % 2) + 0.01f * f);
            a.xyz.push_back(float((v / 2) % 2) * (1.0f + 0.02f * f));
            a.xyz.push_back(float(v / 4) + 0.1f * std::sin(0.3f * f + v));
        }
    auto bytes = encode(a, {{STM_PARAM_MODE, 0}, {STM_PARAM_OMEGA, 0.9999}, {STM_PARAM_BLOCK_FRAMES, 16}});
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    std::vector<uint8_t> types(stm_decoder_num_cells(dec));
    std::vector<uint32_t> offsets(types.size() + 1), conn(stm_decoder_connectivity_size(dec));
    REQUIRE(stm_decoder_get_cells(dec, types.data(), offsets.data(), conn.data()) == STM_OK);
    REQUIRE(types == a.cell_types);
    REQUIRE(offsets == a.cell_offsets);
    REQUIRE(conn == a.connectivity);
    stm_decoder_free(dec);
    CHECK(kg_error(a, decode_all(bytes)) <= 1.01);
}

TEST_CASE("polygons without types are stored as triangles quads or polygons", "[mesh]")
{
    Animation a = make_wave(3, 3, 4);
    // Replace the cells: one quad and two triangles, no types given.
    const uint32_t offsets[4] = {0, 4, 7, 10};
    const uint32_t pts[10] = {0, 1, 4, 3, 1, 2, 5, 1, 5, 4};
    stm_encoder *enc;
    std::vector<uint8_t> out;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, 9, 3, nullptr, offsets, pts) == STM_OK);
    REQUIRE(stm_encoder_open_callback(
                enc,
                [](void *o, const void *d, size_t n) {
                    auto *v = static_cast<std::vector<uint8_t> *>(o);
                    v->insert(v->end(), (const uint8_t *)d, (const uint8_t *)d + n);
                    return 0;
                },
                &out) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, a.xyz.data(), 4, nullptr) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    stm_encoder_free(enc);
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, out.data(), out.size()) == STM_OK);
    uint8_t types[3];
    REQUIRE(stm_decoder_get_cells(dec, types, nullptr, nullptr) == STM_OK);
    CHECK(types[0] == STM_CELL_QUAD);
    CHECK(types[1] == STM_CELL_TRIANGLE);
    CHECK(types[2] == STM_CELL_TRIANGLE);
    stm_decoder_free(dec);
}

TEST_CASE("the edge graph is the sorted set of every cell's edges", "[mesh]")
{
    // Random cells of several types on few vertices, with hubs (a vertex in many cells:
    // more than 32 neighbours), repeated and degenerate cells, against a std::set.
    std::mt19937 rng(18);
    for (int m = 0; m < 20; m++) {
        const uint32_t nv = 5 + (uint32_t)(rng() % 400);
        std::vector<uint8_t> types;
        std::vector<uint32_t> offsets{0}, pts;
        std::vector<std::set<uint32_t>> ref(nv);
        const int ncells = 1 + (int)(rng() % 3000);
        for (int c = 0; c < ncells; c++) {
            static const uint8_t kinds[] = {STM_CELL_TRIANGLE, STM_CELL_TRIANGLE, STM_CELL_QUAD,
                                            STM_CELL_POLYGON, STM_CELL_LINE, STM_CELL_TETRA,
                                            STM_CELL_POLY_LINE, STM_CELL_VERTEX};
            const uint8_t type = kinds[rng() % 8];
            const uint32_t np = type == STM_CELL_TRIANGLE ? 3 : type == STM_CELL_QUAD ? 4
                                : type == STM_CELL_POLYGON ? 5 + rng() % 4
                                : type == STM_CELL_LINE ? 2 : type == STM_CELL_TETRA ? 4
                                : type == STM_CELL_POLY_LINE ? 3 : 1;
            std::vector<uint32_t> p;
            for (uint32_t k = 0; k < np; k++)
                p.push_back(c % 5 == 0 && k == 0 ? 0 : (uint32_t)(rng() % (rng() % 4 ? 12 : nv)) % nv);
            // The edges of the cell, as mesh.c defines them.
            std::vector<std::pair<uint32_t, uint32_t>> e;
            if (type == STM_CELL_TETRA)
                e = {{p[0], p[1]}, {p[1], p[2]}, {p[2], p[0]}, {p[0], p[3]}, {p[1], p[3]}, {p[2], p[3]}};
            else if (type == STM_CELL_LINE || type == STM_CELL_POLY_LINE)
                for (uint32_t k = 0; k + 1 < np; k++)
                    e.push_back({p[k], p[k + 1]});
            else if (type != STM_CELL_VERTEX)
                for (uint32_t k = 0; k < np; k++)
                    e.push_back({p[k], p[(k + 1) % np]});
            for (auto &x : e)
                if (x.first != x.second) {
                    ref[x.first].insert(x.second);
                    ref[x.second].insert(x.first);
                }
            types.push_back(type);
            pts.insert(pts.end(), p.begin(), p.end());
            offsets.push_back((uint32_t)pts.size());
        }
        stm__mem mem;
        stm__graph g;
        stm__mem_init(&mem, nullptr);
        REQUIRE(stm__graph_build(&mem, &g, nv, types.size(), types.data(), offsets.data(),
                                 pts.data()) == STM_OK);
        size_t edges = 0;
        for (uint32_t v = 0; v < nv; v++) {
            INFO("mesh " << m << " vertex " << v);
            REQUIRE(g.start[v + 1] - g.start[v] == ref[v].size());
            REQUIRE(std::equal(ref[v].begin(), ref[v].end(), g.adj + g.start[v]));
            edges += ref[v].size();
        }
        REQUIRE(g.num_edges == edges / 2);
        stm__graph_free(&mem, &g);
    }
}
