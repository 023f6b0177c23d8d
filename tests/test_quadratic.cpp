// Quadratic finite-element cells (stm.h's STM_CELL_QUADRATIC_* and the biquadratic and
// triquadratic ones, format 1.5): their tables (point counts, edges, faces split into
// linear pieces), round trips of a mesh of every type through the encoder and decoder
// (CONN encodings 1 and 2), mixed with linear cells, the vertex-normal metric on them,
// the format version rules, and hostile CONN chunks.
extern "C" {
#include "coding/conn_codec.h"
#include "mesh.h"
}

#include "test_support.hpp"

#include <catch2/catch.hpp>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace {

struct QType {
    uint8_t type;
    int points;
    size_t edges; // of one cell: mesh.c's table
    const char *name;
};

const QType kTypes[] = {
    {STM_CELL_QUADRATIC_EDGE, 3, 2, "quadratic edge"},
    {STM_CELL_QUADRATIC_TRIANGLE, 6, 6, "quadratic triangle"},
    {STM_CELL_QUADRATIC_QUAD, 8, 8, "quadratic quad"},
    {STM_CELL_QUADRATIC_TETRA, 10, 12, "quadratic tetra"},
    {STM_CELL_QUADRATIC_HEXAHEDRON, 20, 24, "quadratic hexahedron"},
    {STM_CELL_QUADRATIC_WEDGE, 15, 18, "quadratic wedge"},
    {STM_CELL_QUADRATIC_PYRAMID, 13, 16, "quadratic pyramid"},
    {STM_CELL_BIQUADRATIC_QUAD, 9, 12, "biquadratic quad"},
    {STM_CELL_TRIQUADRATIC_HEXAHEDRON, 27, 54, "triquadratic hexahedron"},
    {STM_CELL_BIQUADRATIC_TRIANGLE, 7, 9, "biquadratic triangle"},
};

bool is_3d(uint8_t t)
{
    size_t count = 0;
    return stm__cell_faces(t, &count) != nullptr;
}

const float *point(const stmtest::Animation &a, uint64_t f, uint32_t v)
{
    return a.frame(f) + 3 * (size_t)v;
}

// Sum over the pieces (each fanned from its first point) of the signed volume
// p0 . (p1 x p2) / 6 and of the area vector (p1 - p0) x (p2 - p0) / 2.
void pieces_measure(const stmtest::Animation &a, const uint32_t *p, const uint8_t (*table)[4],
                    size_t count, double *volume, double area[3])
{
    for (size_t f = 0; f < count; f++) {
        int n = table[f][3] == 255 ? 3 : 4;
        for (int k = 1; k + 1 < n; k++) {
            const float *p0 = point(a, 0, p[table[f][0]]), *p1 = point(a, 0, p[table[f][k]]),
                        *p2 = point(a, 0, p[table[f][k + 1]]);
            double u[3], w[3], c[3];
            for (int q = 0; q < 3; q++)
                u[q] = (double)p1[q] - p0[q], w[q] = (double)p2[q] - p0[q];
            c[0] = u[1] * w[2] - u[2] * w[1];
            c[1] = u[2] * w[0] - u[0] * w[2];
            c[2] = u[0] * w[1] - u[1] * w[0];
            for (int q = 0; q < 3; q++)
                area[q] += 0.5 * c[q];
            *volume += (p0[0] * c[0] + p0[1] * c[1] + p0[2] * c[2]) / 6.0;
        }
    }
}

stmtest::Animation concat(const stmtest::Animation &x, const stmtest::Animation &y)
{
    REQUIRE(x.num_frames == y.num_frames);
    stmtest::Animation a;
    a.num_vertices = x.num_vertices + y.num_vertices;
    a.num_frames = x.num_frames;
    for (uint64_t f = 0; f < x.num_frames; f++) {
        a.xyz.insert(a.xyz.end(), x.frame(f), x.frame(f) + 3 * (size_t)x.num_vertices);
        for (uint32_t v = 0; v < 3 * y.num_vertices; v++)
            a.xyz.push_back(y.frame(f)[v] + (v % 3 == 0 ? 1.5f : 0.0f));
    }
    a.cell_types = x.cell_types;
    a.cell_types.insert(a.cell_types.end(), y.cell_types.begin(), y.cell_types.end());
    a.connectivity = x.connectivity;
    for (uint32_t id : y.connectivity)
        a.connectivity.push_back(id + x.num_vertices);
    a.cell_offsets = x.cell_offsets;
    for (size_t c = 1; c < y.cell_offsets.size(); c++)
        a.cell_offsets.push_back(y.cell_offsets[c] + (uint32_t)x.connectivity.size());
    return a;
}

struct Read {
    stm_status open = STM_OK, cells = STM_OK;
    unsigned version = 0;
    uint64_t conn_bytes = 0;
    uint32_t conn_encoding = 0;
    std::vector<uint8_t> types;
    std::vector<uint32_t> offsets, points;
    std::vector<float> xyz;
    std::string detail;
};

Read read_all(const std::vector<uint8_t> &bytes, bool frames = true)
{
    Read r;
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    r.open = stm_decoder_open_memory(dec, bytes.data(), bytes.size());
    if (r.open == STM_OK) {
        r.version = stm_decoder_format_version(dec);
        r.conn_bytes = stm_decoder_connectivity_bytes(dec);
        r.conn_encoding = stm_decoder_connectivity_encoding(dec);
        size_t nc = stm_decoder_num_cells(dec), total = stm_decoder_connectivity_size(dec);
        r.types.resize(nc + 1);
        r.offsets.resize(nc + 1);
        r.points.resize(total + 1);
        r.cells = stm_decoder_get_cells(dec, r.types.data(), r.offsets.data(), r.points.data());
        if (r.cells == STM_OK) {
            r.types.resize(nc);
            r.points.resize(total);
            for (size_t k = 0; k < total; k++)
                REQUIRE(r.points[k] < stm_decoder_num_vertices(dec));
            if (frames) {
                r.xyz.resize((size_t)stm_decoder_num_frames(dec) * 3 *
                             stm_decoder_num_vertices(dec));
                REQUIRE(stm_decoder_read_frames(dec, 0, stm_decoder_num_frames(dec),
                                                r.xyz.data()) == STM_OK);
            }
        }
    }
    r.detail = stm_decoder_error_detail(dec);
    stm_decoder_free(dec);
    return r;
}

void check_round_trip(const stmtest::Animation &a, const Read &r, double bound, unsigned minor)
{
    REQUIRE(r.open == STM_OK);
    REQUIRE(r.cells == STM_OK);
    CHECK(r.version == 256u + minor);
    REQUIRE(r.types == a.cell_types);
    REQUIRE(r.offsets == a.cell_offsets);
    REQUIRE(r.points == a.connectivity);
    REQUIRE(r.xyz.size() == a.xyz.size());
    double worst = 0;
    for (size_t k = 0; k < a.xyz.size(); k++)
        worst = std::max(worst, std::fabs((double)r.xyz[k] - a.xyz[k]));
    CHECK(worst <= bound * 1.0001);
}

using stmtest::fix_header_crc;

uint32_t header_size(const std::vector<uint8_t> &b)
{
    return b[12] | b[13] << 8 | b[14] << 16 | (uint32_t)b[15] << 24;
}

uint64_t conn_body_size(const std::vector<uint8_t> &b)
{
    uint64_t s = 0;
    for (int k = 7; k >= 0; k--)
        s = s << 8 | b[header_size(b) + 8 + k];
    return s;
}

// Recomputes the CRCs of the CONN chunk (body, then its header) after an edit of its body.
void fix_conn_crc(std::vector<uint8_t> &b)
{
    size_t at = header_size(b);
    uint32_t crc = (uint32_t)crc32(0, b.data() + at + 24, (uInt)conn_body_size(b));
    for (int k = 0; k < 4; k++)
        b[at + 16 + k] = (uint8_t)(crc >> (8 * k));
    crc = (uint32_t)crc32(0, b.data() + at, 20);
    for (int k = 0; k < 4; k++)
        b[at + 20 + k] = (uint8_t)(crc >> (8 * k));
}

const stmtest::Params kTrajectory = {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                     {STM_PARAM_MAX_ERROR, 1e-3}};
// Codec 2 (CONN encoding 1) promises no bound: its positions are checked loosely.
const stmtest::Params kQuantized = {{STM_PARAM_CODEC, STM_CODEC_QUANTIZED}};

double bound_of(const stmtest::Params &params)
{
    return params == kTrajectory ? 1e-3 : 0.5;
}

// The format minor version of a file: codec 3's are 1.8 (0.12.0, its entropy model 1),
// the others 1.6 (0.9.0), quadratic cells (1.5) or not.
unsigned minor_of(const stmtest::Params &params)
{
    return params == kTrajectory ? 8u : 6u;
}

} // namespace

TEST_CASE("quadratic cells: point counts, edges, format version", "[mesh][quadratic]")
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    for (const QType &t : kTypes) {
        INFO(t.name);
        CHECK(stm__cell_point_count(t.type) == t.points);
        CHECK(stm__cell_format_minor(t.type) == 5);
        size_t count = 0;
        const uint8_t(*edges)[2] = stm__cell_quadratic_edges(t.type, &count);
        REQUIRE(edges != nullptr);
        CHECK(count == t.edges);
        CHECK(count <= 2u * (size_t)t.points); // conn_codec.c's list pool
        // Every point of the cell is on an edge, every edge between two points of it.
        std::vector<int> seen((size_t)t.points, 0);
        for (size_t e = 0; e < count; e++) {
            REQUIRE(edges[e][0] < t.points);
            REQUIRE(edges[e][1] < t.points);
            CHECK(edges[e][0] != edges[e][1]);
            seen[edges[e][0]] = seen[edges[e][1]] = 1;
        }
        for (int k = 0; k < t.points; k++)
            CHECK(seen[(size_t)k] == 1);
        // One cell: its edges, all distinct.
        std::vector<uint32_t> ids((size_t)t.points), offsets{0, (uint32_t)t.points};
        for (int k = 0; k < t.points; k++)
            ids[(size_t)k] = (uint32_t)k;
        stm__graph g;
        REQUIRE(stm__graph_build(&mem, &g, (uint32_t)t.points, 1, &t.type, offsets.data(),
                                 ids.data()) == STM_OK);
        CHECK(g.num_edges == t.edges);
        stm__graph_free(&mem, &g);
        // A wrong point count is refused, naming the type.
        char detail[STM__DETAIL_SIZE];
        std::vector<uint32_t> bad_offsets{0, (uint32_t)t.points - 1};
        CHECK(stm__cells_validate((uint32_t)t.points, 1, &t.type, bad_offsets.data(), ids.data(),
                                  detail) == STM_ERROR_INVALID_ARGUMENT);
        CHECK(std::string(detail).find("type " + std::to_string(t.type)) != std::string::npos);
    }
    for (uint8_t linear : {STM_CELL_VERTEX, STM_CELL_LINE, STM_CELL_POLY_LINE, STM_CELL_TRIANGLE,
                           STM_CELL_POLYGON, STM_CELL_QUAD, STM_CELL_TETRA, STM_CELL_HEXAHEDRON,
                           STM_CELL_WEDGE, STM_CELL_PYRAMID})
        CHECK(stm__cell_format_minor(linear) == 0);
    // Still refused: variable-order Lagrange and Bezier cells, polyhedra, the other
    // quadratic variants.
    for (unsigned refused : {30u, 31u, 32u, 33u, 35u, 36u, 37u, 42u, 68u, 69u, 71u, 72u, 77u})
        CHECK(stm__cell_point_count((uint8_t)refused) == 0);
}

TEST_CASE("quadratic cells: 3D faces close each cell outward, 2D pieces tile it",
          "[mesh][quadratic]")
{
    for (const QType &t : kTypes) {
        INFO(t.name);
        if (t.type == STM_CELL_QUADRATIC_EDGE)
            continue;
        stmtest::Animation a = stmtest::make_fe_mesh(t.type, 1, 1);
        // At rest every cell is straight-sided: its pieces measure the linear cell.
        double total_volume = 0, total_area = 0;
        for (size_t c = 0; c + 1 < a.cell_offsets.size(); c++) {
            const uint32_t *p = a.connectivity.data() + a.cell_offsets[c];
            size_t count = 0;
            double volume = 0, area[3] = {0, 0, 0};
            if (is_3d(t.type)) {
                const uint8_t(*faces)[4] = stm__cell_faces(t.type, &count);
                pieces_measure(a, p, faces, count, &volume, area);
                CHECK(volume > 1e-3); // outward
                CHECK(std::fabs(area[0]) + std::fabs(area[1]) + std::fabs(area[2]) <
                      1e-6); // closed
                total_volume += volume;
            } else {
                const uint8_t(*tiles)[4] = stm__cell_tiles(t.type, &count);
                REQUIRE(tiles != nullptr);
                pieces_measure(a, p, tiles, count, &volume, area);
                CHECK(area[2] > 1e-3);
                CHECK(std::fabs(area[0]) + std::fabs(area[1]) < 1e-9);
                total_area += area[2];
            }
            for (size_t f = 0; f < count; f++) {
                const uint8_t(*table)[4] =
                    is_3d(t.type) ? stm__cell_faces(t.type, &count) : stm__cell_tiles(t.type, &count);
                for (int k = 0; k < 4; k++)
                    CHECK((table[f][k] == 255 ? k == 3 : table[f][k] < t.points));
            }
        }
        if (is_3d(t.type))
            CHECK(total_volume == Approx(1.0).epsilon(1e-5)); // the unit cube
        else
            CHECK(total_area == Approx(1.0).epsilon(1e-5)); // the unit square
    }
}

TEST_CASE("quadratic cells: a mesh of every type round-trips, cells exact, positions bounded",
          "[quadratic][roundtrip]")
{
    for (const QType &t : kTypes) {
        INFO(t.name);
        const uint32_t n = t.type == STM_CELL_QUADRATIC_EDGE ? 40 : is_3d(t.type) ? 3 : 8;
        stmtest::Animation a = stmtest::make_fe_mesh(t.type, n, 9);
        for (const stmtest::Params &params : {kTrajectory, kQuantized}) {
            std::vector<uint8_t> bytes = stmtest::encode(a, params, 4);
            REQUIRE(bytes[10] == minor_of(params));
            REQUIRE(bytes[11] == 0);
            // Codec 3 codes the cells with encoding 2, codec 2 with encoding 1.
            CHECK(bytes[header_size(bytes) + 24] == (params == kTrajectory ? 2 : 1));
            Read r = read_all(bytes);
            check_round_trip(a, r, bound_of(params), minor_of(params));
            CHECK(r.conn_encoding == (params == kTrajectory ? 2u : 1u)); // as the decoder says
        }
    }
}

TEST_CASE("quadratic cells: mixed with linear cells, and linear files alike",
          "[quadratic][roundtrip]")
{
    stmtest::Animation lin = stmtest::make_fe_mesh(STM_CELL_TETRA, 3, 6);
    stmtest::Animation quad = stmtest::make_fe_mesh(STM_CELL_QUADRATIC_HEXAHEDRON, 2, 6);
    stmtest::Animation tri = stmtest::make_fe_mesh(STM_CELL_QUADRATIC_TRIANGLE, 4, 6);
    stmtest::Animation a = concat(concat(lin, quad), tri);
    for (const stmtest::Params &params : {kTrajectory, kQuantized}) {
        std::vector<uint8_t> bytes = stmtest::encode(a, params, 5);
        CHECK(bytes[10] == minor_of(params));
        check_round_trip(a, read_all(bytes), bound_of(params), minor_of(params));
        std::vector<uint8_t> linear = stmtest::encode(lin, params, 5);
        CHECK(linear[10] == minor_of(params)); // quadratic cells or not
    }
    // Interleaved cells.
    stmtest::Animation mixed = a;
    mixed.cell_types.clear();
    mixed.connectivity.clear();
    mixed.cell_offsets = {0};
    size_t nl = lin.cell_types.size(), nq = a.cell_types.size() - nl;
    for (size_t k = 0; k < std::max(nl, nq); k++)
        for (size_t c : {k, nl + k})
            if ((c < nl && k < nl) || (c >= nl && k < nq)) {
                mixed.cell_types.push_back(a.cell_types[c]);
                mixed.connectivity.insert(mixed.connectivity.end(),
                                          a.connectivity.begin() + a.cell_offsets[c],
                                          a.connectivity.begin() + a.cell_offsets[c + 1]);
                mixed.cell_offsets.push_back((uint32_t)mixed.connectivity.size());
            }
    REQUIRE(mixed.cell_types.size() == a.cell_types.size());
    check_round_trip(mixed, read_all(stmtest::encode(mixed, kTrajectory, 5)), 1e-3, 8u);
}

TEST_CASE("quadratic cells: the vertex-normal metric shades their linear pieces",
          "[quadratic][metrics][normals]")
{
    std::mt19937 rng(5);
    for (const QType &t : kTypes) {
        INFO(t.name);
        if (t.type == STM_CELL_QUADRATIC_EDGE)
            continue;
        stmtest::Animation a = stmtest::make_fe_mesh(t.type, 2, 2);
        std::vector<float> b = a.xyz;
        std::uniform_real_distribution<float> jitter(-0.02f, 0.02f);
        for (float &x : b)
            x += jitter(rng);
        // The same surface as linear cells: the 2D pieces as polygons, or the boundary
        // pieces of the 3D cells, found by hand as the pieces no other cell has.
        std::vector<uint8_t> types;
        std::vector<uint32_t> offsets{0}, points;
        std::vector<std::vector<uint32_t>> all, keys;
        for (size_t c = 0; c + 1 < a.cell_offsets.size(); c++) {
            size_t count = 0;
            const uint8_t(*table)[4] = is_3d(t.type) ? stm__cell_faces(t.type, &count)
                                                     : stm__cell_tiles(t.type, &count);
            for (size_t f = 0; f < count; f++) {
                std::vector<uint32_t> piece;
                for (int k = 0; k < 4; k++)
                    if (table[f][k] != 255)
                        piece.push_back(a.connectivity[a.cell_offsets[c] + table[f][k]]);
                all.push_back(piece);
                std::sort(piece.begin(), piece.end());
                keys.push_back(piece);
            }
        }
        for (size_t i = 0; i < all.size(); i++) {
            if (is_3d(t.type) && std::count(keys.begin(), keys.end(), keys[i]) > 1)
                continue;
            types.push_back(STM_CELL_POLYGON);
            points.insert(points.end(), all[i].begin(), all[i].end());
            offsets.push_back((uint32_t)points.size());
        }
        stm_normal_error q, l;
        REQUIRE(stm_metric_normal_error(a.num_vertices, a.num_frames, a.xyz.data(), b.data(),
                                        a.cell_types.size(), a.cell_types.data(),
                                        a.cell_offsets.data(), a.connectivity.data(), nullptr,
                                        &q) == STM_OK);
        REQUIRE(stm_metric_normal_error(a.num_vertices, a.num_frames, a.xyz.data(), b.data(),
                                        types.size(), types.data(), offsets.data(),
                                        points.data(), nullptr, &l) == STM_OK);
        CHECK(q.counted == l.counted);
        CHECK(q.faceless == l.faceless);
        CHECK(q.mean_deg > 0.1);
        CHECK(q.mean_deg == Approx(l.mean_deg).epsilon(1e-9));
        CHECK(q.max_deg == Approx(l.max_deg).epsilon(1e-9));
        if (t.type == STM_CELL_TRIQUADRATIC_HEXAHEDRON)
            CHECK(q.faceless == 27); // the 3 x 3 x 3 nodes inside the 5 x 5 x 5
        if (!is_3d(t.type))
            CHECK(q.faceless == 0);
    }
}

TEST_CASE("quadratic cells: format 1.5, refused by older versions' rules",
          "[quadratic][hostile]")
{
    stmtest::Animation a = stmtest::make_fe_mesh(STM_CELL_QUADRATIC_TETRA, 2, 4);
    for (const stmtest::Params &params : {kTrajectory, kQuantized}) {
        std::vector<uint8_t> bytes = stmtest::encode(a, params);
        REQUIRE(bytes[10] == minor_of(params));
        // A newer header: unsupported (what a 1.5 reader, library 0.8.0, says of a 1.6
        // file).
        std::vector<uint8_t> newer(bytes);
        newer[10] = STM_FORMAT_VERSION_MINOR + 1;
        fix_header_crc(newer);
        Read r = read_all(newer);
        CHECK(r.open == STM_ERROR_UNSUPPORTED);
        CHECK(r.detail.find("1." + std::to_string(STM_FORMAT_VERSION_MINOR + 1)) !=
              std::string::npos);
        // A 1.4 header with quadratic cells: no 1.4 writer wrote it, corrupt when the
        // cells are decoded.  The file is cut before its index, whose 1.6 layout a 1.4
        // header would misread at open: the scan then keeps no segment (their 1.6
        // layout neither) and the cells are decoded on their own.
        uint64_t index_at = 0;
        for (int k = 7; k >= 0; k--)
            index_at = index_at << 8 | bytes[bytes.size() - 16 + (size_t)k];
        REQUIRE(index_at < bytes.size());
        std::vector<uint8_t> older(bytes.begin(), bytes.begin() + (long)index_at);
        older[10] = 4;
        fix_header_crc(older);
        r = read_all(older);
        REQUIRE(r.open == STM_OK);
        CHECK(r.cells == STM_ERROR_CORRUPT);
        CHECK(r.detail.find("format 1.5") != std::string::npos);
    }
}

TEST_CASE("quadratic cells: a cell whose point count does not fit its type is corrupt",
          "[quadratic][hostile]")
{
    // Encoding 1 stores each cell's size: retype the first quadratic tetra (10 points)
    // as a quadratic quad (8), or as a type of no fixed size, and rewrite the chunk.
    stmtest::Animation a = stmtest::make_fe_mesh(STM_CELL_QUADRATIC_TETRA, 2, 3);
    std::vector<uint8_t> bytes = stmtest::encode(a, kQuantized);
    size_t at = header_size(bytes), body = (size_t)conn_body_size(bytes);
    REQUIRE(bytes[at + 24] == 1);
    uint64_t raw_size = 0;
    for (int k = 7; k >= 0; k--)
        raw_size = raw_size << 8 | bytes[at + 24 + 8 + k];
    for (uint8_t retype : {(uint8_t)STM_CELL_QUADRATIC_QUAD, (uint8_t)STM_CELL_TRIQUADRATIC_HEXAHEDRON,
                           (uint8_t)30 /* VTK_QUADRATIC_LINEAR_QUAD */}) {
        INFO("retyped as " << (int)retype);
        std::vector<uint8_t> raw((size_t)raw_size);
        uLongf got = (uLongf)raw.size();
        REQUIRE(uncompress(raw.data(), &got, bytes.data() + at + 40, (uLong)(body - 16)) == Z_OK);
        REQUIRE(got == raw.size());
        REQUIRE(raw[0] == STM_CELL_QUADRATIC_TETRA);
        raw[0] = retype;
        std::vector<uint8_t> z(compressBound((uLong)raw.size()));
        uLongf zsize = (uLongf)z.size();
        REQUIRE(compress2(z.data(), &zsize, raw.data(), (uLong)raw.size(), 6) == Z_OK);
        z.resize(zsize);
        std::vector<uint8_t> bad(bytes.begin(), bytes.begin() + (long)at + 40);
        uint64_t new_body = 16 + z.size();
        for (int k = 0; k < 8; k++)
            bad[at + 8 + k] = (uint8_t)(new_body >> (8 * k));
        bad.insert(bad.end(), z.begin(), z.end());
        fix_conn_crc(bad);
        // The stream ends after CONN (the rest would sit at other offsets): it opens as
        // a cut file without segments, and its cells are corrupt.
        Read r = read_all(bad, false);
        REQUIRE(r.open == STM_OK);
        CHECK(r.cells == STM_ERROR_CORRUPT);
    }
}

TEST_CASE("quadratic cells: truncated and bit-flipped CONN chunks fail cleanly",
          "[quadratic][hostile]")
{
    std::mt19937 rng(21);
    for (const QType &t : kTypes) {
        INFO(t.name);
        stmtest::Animation a = stmtest::make_fe_mesh(t.type, 2, 3);
        for (const stmtest::Params &params : {kTrajectory, kQuantized}) {
            std::vector<uint8_t> bytes = stmtest::encode(a, params);
            size_t at = header_size(bytes), body = (size_t)conn_body_size(bytes);
            for (int trial = 0; trial < 40; trial++) {
                std::vector<uint8_t> bad(bytes);
                if (trial % 4 == 0) {
                    bad.resize(at + rng() % (24 + body)); // cut inside CONN
                } else {
                    // Flip bits inside the coded cells and fix the CRCs, so that the
                    // decoder decodes them.
                    int flips = 1 + (int)(rng() % 3);
                    for (int k = 0; k < flips; k++)
                        bad[at + 24 + 16 + rng() % (body - 16)] ^= (uint8_t)(1u << (rng() % 8));
                    fix_conn_crc(bad);
                }
                Read r = read_all(bad, false);
                if (r.open == STM_OK)
                    CHECK((r.cells == STM_OK || r.cells == STM_ERROR_CORRUPT));
                else
                    CHECK((r.open == STM_ERROR_CORRUPT || r.open == STM_ERROR_TRUNCATED));
            }
        }
        // The coded stream alone, cut at every length and flipped, through the decoder.
        stm__mem mem;
        stm__mem_init(&mem, nullptr);
        stm__cells in;
        in.num_vertices = a.num_vertices;
        in.num_cells = a.cell_types.size();
        in.types = a.cell_types.data();
        in.offsets = a.cell_offsets.data();
        in.points = a.connectivity.data();
        stm__buf buf;
        stm__buf_init(&buf, &mem);
        REQUIRE(stm__conn_encode(&mem, &in, &buf, nullptr) == STM_OK);
        std::vector<uint8_t> stream(buf.data, buf.data + buf.size);
        stm__buf_free(&buf);
        for (size_t cut = 0; cut < stream.size(); cut += 1 + stream.size() / 50) {
            stm__cells out;
            stm_status st = stm__conn_decode(&mem, stream.data(), cut, a.num_vertices,
                                             in.num_cells, a.connectivity.size(), &out, nullptr);
            CHECK((st == STM_OK || st == STM_ERROR_CORRUPT));
            if (st == STM_OK)
                stm__cells_free(&mem, &out);
        }
        for (int trial = 0; trial < 30; trial++) {
            std::vector<uint8_t> bad(stream);
            bad[rng() % bad.size()] ^= (uint8_t)(1u << (rng() % 8));
            stm__cells out;
            stm_status st = stm__conn_decode(&mem, bad.data(), bad.size(), a.num_vertices,
                                             in.num_cells, a.connectivity.size(), &out, nullptr);
            CHECK((st == STM_OK || st == STM_ERROR_CORRUPT));
            if (st == STM_OK) {
                CHECK(stm__cells_validate(a.num_vertices, out.num_cells, out.types, out.offsets,
                                          out.points, nullptr) == STM_OK);
                stm__cells_free(&mem, &out);
            }
        }
    }
}

TEST_CASE("quadratic cells: CONN bytes per cell", "[quadratic][.measure]")
{
    for (const QType &t : kTypes) {
        const uint32_t n = t.type == STM_CELL_QUADRATIC_EDGE ? 1000 : is_3d(t.type) ? 10 : 40;
        stmtest::Animation a = stmtest::make_fe_mesh(t.type, n, 1);
        Read coded = read_all(stmtest::encode(a, kTrajectory), false);
        Read zlib = read_all(stmtest::encode(a, kQuantized), false);
        size_t cells = a.cell_types.size();
        std::printf("%-24s %7zu cells %7u points: encoding 2 %8llu B (%6.2f B/cell), "
                    "encoding 1 %8llu B (%6.2f B/cell)\n",
                    t.name, cells, a.num_vertices, (unsigned long long)coded.conn_bytes,
                    (double)coded.conn_bytes / (double)cells,
                    (unsigned long long)zlib.conn_bytes, (double)zlib.conn_bytes / (double)cells);
    }
}
