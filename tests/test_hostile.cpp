// Hostile input, round two (issue 19): the rows of its table that are the library's,
// each as a regression test.  Work and memory bounded on any mesh (rows 1-4), no
// finished file that cannot be decoded (row 5), header counts checked against the
// file (row 11), segment times checked against the index (row 12).
#include "stm.h"
#include "test_support.hpp"

extern "C" {
#include "../fuzz/fuzz_common.h"
}

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

using stmtest::Animation;

namespace {

// Peak bytes live through an allocator.
struct PeakAlloc {
    size_t live = 0, peak = 0;
    stm_allocator hooks{};
    PeakAlloc()
    {
        hooks.alloc = [](void *o, size_t n) -> void * {
            auto *a = static_cast<PeakAlloc *>(o);
            auto *p = static_cast<unsigned char *>(std::malloc(n + 16));
            if (!p)
                return nullptr;
            std::memcpy(p, &n, sizeof n);
            a->live += n;
            if (a->live > a->peak)
                a->peak = a->live;
            return p + 16;
        };
        hooks.free = [](void *o, void *ptr) {
            if (!ptr)
                return;
            auto *p = static_cast<unsigned char *>(ptr) - 16;
            size_t n;
            std::memcpy(&n, p, sizeof n);
            static_cast<PeakAlloc *>(o)->live -= n;
            std::free(p);
        };
        hooks.opaque = this;
    }
};

// A few frames of small motion over the given rest positions and cells.
Animation animate(const std::vector<float> &rest, const std::vector<uint8_t> &types,
                  const std::vector<uint32_t> &offsets, const std::vector<uint32_t> &points,
                  uint64_t frames = 5)
{
    Animation a;
    a.num_vertices = (uint32_t)(rest.size() / 3);
    a.num_frames = frames;
    a.cell_types = types;
    a.cell_offsets = offsets;
    a.connectivity = points;
    for (uint64_t f = 0; f < frames; f++)
        for (size_t i = 0; i < rest.size(); i += 3) {
            a.xyz.push_back(rest[i] + 0.01f * std::sin(0.3f * f + 3 * rest[i + 1]));
            a.xyz.push_back(rest[i + 1]);
            a.xyz.push_back(rest[i + 2] + 0.01f * std::cos(0.2f * f + 2 * rest[i]));
        }
    return a;
}

void add_triangle(std::vector<uint8_t> &types, std::vector<uint32_t> &offsets,
                  std::vector<uint32_t> &points, uint32_t a, uint32_t b, uint32_t c)
{
    types.push_back(STM_CELL_TRIANGLE);
    points.insert(points.end(), {a, b, c});
    offsets.push_back((uint32_t)points.size());
}

// The meshes of issue 19: a fan around one vertex, one polygon of many corners, one
// triangle repeated, many triangles on few vertices; and a grid of as many triangles.
Animation pathological(const std::string &kind, uint32_t n)
{
    std::vector<float> rest;
    std::vector<uint8_t> types;
    std::vector<uint32_t> offsets{0}, points;
    if (kind == "fan" || kind == "polygon") {
        if (kind == "fan")
            rest.insert(rest.end(), {0, 0, 0});
        for (uint32_t i = 0; i < n; i++) {
            const float t = 6.2831853f * (float)i / (float)n;
            rest.insert(rest.end(), {std::cos(t), std::sin(t), 0});
        }
        if (kind == "fan") {
            for (uint32_t i = 0; i < n; i++)
                add_triangle(types, offsets, points, 0, 1 + i, 1 + (i + 1) % n);
        } else {
            types.push_back(STM_CELL_POLYGON);
            for (uint32_t i = 0; i < n; i++)
                points.push_back(i);
            offsets.push_back((uint32_t)points.size());
        }
    } else if (kind == "repeat" || kind == "dense") {
        const uint32_t V = kind == "repeat" ? 8 : 64;
        for (uint32_t v = 0; v < V; v++)
            rest.insert(rest.end(), {(float)(v % 4), (float)(v / 4), 0.1f * (float)(v % 3)});
        uint32_t s = 1;
        for (uint32_t t = 0; types.size() < n; t++) {
            uint32_t a, b, c;
            if (kind == "repeat") {
                a = t % 2;
                b = 2 + t % 2;
                c = 5;
            } else {
                s = s * 1103515245u + 12345u;
                a = (s >> 8) % V;
                b = (s >> 16) % V;
                c = (s >> 24) % V;
            }
            if (a != b && b != c && a != c)
                add_triangle(types, offsets, points, a, b, c);
        }
    } else { // grid
        const uint32_t k = (uint32_t)std::sqrt(n / 2.0) + 1;
        for (uint32_t j = 0; j < k; j++)
            for (uint32_t i = 0; i < k; i++)
                rest.insert(rest.end(), {(float)i / k, (float)j / k, 0});
        for (uint32_t j = 0; j + 1 < k && types.size() < n; j++)
            for (uint32_t i = 0; i + 1 < k && types.size() < n; i++) {
                const uint32_t a = j * k + i;
                add_triangle(types, offsets, points, a, a + 1, a + k);
                add_triangle(types, offsets, points, a + 1, a + k + 1, a + k);
            }
    }
    return animate(rest, types, offsets, points);
}

struct Measured {
    std::vector<uint8_t> bytes;
    size_t encode_peak = 0, decode_peak = 0;
    double kg = 0;
    stm_status status = STM_OK;
    std::string detail;
};

Measured encode_decode(const Animation &a)
{
    Measured m;
    {
        PeakAlloc alloc;
        stm_encoder *enc;
        REQUIRE(stm_encoder_create(&enc, &alloc.hooks) == STM_OK);
        REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(),
                                     a.cell_types.data(), a.cell_offsets.data(),
                                     a.connectivity.data()) == STM_OK);
        REQUIRE(stm_encoder_open_callback(enc, stmtest::append_bytes, &m.bytes) == STM_OK);
        REQUIRE(stm_encoder_push_frames(enc, a.xyz.data(), a.num_frames, nullptr) == STM_OK);
        // The visual default (STED and vertex normals) may be out of reach on meshes
        // such as these; a miss is reported, and KG 0.5 % is kept either way.
        m.status = stm_encoder_finish(enc);
        m.detail = stm_encoder_error_detail(enc);
        INFO(m.detail);
        REQUIRE((m.status == STM_OK || m.status == STM_WARNING_TARGET_MISSED));
        stm_encoder_free(enc);
        m.encode_peak = alloc.peak;
    }
    PeakAlloc alloc;
    stm_decoder *dec;
    std::vector<float> back(a.xyz.size());
    REQUIRE(stm_decoder_create(&dec, &alloc.hooks) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, m.bytes.data(), m.bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_read_frames(dec, 0, a.num_frames, back.data()) == STM_OK);
    stm_decoder_free(dec);
    m.decode_peak = alloc.peak;
    m.kg = stmtest::kg_error(a, back);
    return m;
}

// Patches a u32 of a stream and repairs every CRC (fuzz_fix_crcs).
void patch_u32(std::vector<uint8_t> &bytes, size_t at, uint32_t v)
{
    fuzz_put32(bytes.data() + at, v);
    fuzz_fix_crcs(bytes.data(), bytes.size());
}

} // namespace

TEST_CASE("pathological meshes cost memory linear in their triangles", "[hostile][mesh]")
{
    // Rows 1-4: the parallelogram listing grew with the square of a fan's triangles
    // (a 200k fan took 114 s to decode; 150k copies of a triangle, 16 GB to encode).
    // Memory is deterministic, so linearity is asserted on it; docs/benchmarks-core.md
    // and bench/bench_meshes.c measure the times.
    const uint32_t T = 60000;
    const Measured grid = encode_decode(pathological("grid", T));
    for (const char *kind : {"fan", "polygon", "repeat", "dense"}) {
        const Animation a = pathological(kind, T);
        const Measured m = encode_decode(a);
        INFO(kind << ": " << a.num_vertices << " vertices, " << a.cell_types.size()
                  << " cells, " << m.bytes.size() << " bytes; encoder peak " << m.encode_peak
                  << " (grid " << grid.encode_peak << "), decoder peak " << m.decode_peak
                  << " (grid " << grid.decode_peak << "), KG " << m.kg << "; "
                  << m.detail);
        REQUIRE(m.kg <= 0.5 * (1 + 1e-4));
        // Within a small multiple of a grid of as many triangles (the grid has about
        // half as many vertices as triangles, a fan as many as triangles).
        REQUIRE(m.encode_peak <= 4 * grid.encode_peak + (4u << 20));
        REQUIRE(m.decode_peak <= 4 * grid.decode_peak + (4u << 20));
    }
}

TEST_CASE("coordinates of any magnitude are coded or refused, never written undecodable",
          "[hostile][input]")
{
    // Row 5: near 1e32 the trajectory codec wrote steps beyond the format's limit; at
    // 1e38 the paper codecs wrote factors that overflow float32.
    const Animation base = stmtest::make_wave(4, 2, 6);
    for (double scale : {1e30, 1e32, 1e35, 1e37, 1e38}) {
        for (int codec : {STM_CODEC_TRAJECTORY, STM_CODEC_QUANTIZED, STM_CODEC_PAPER}) {
            Animation a = base;
            for (float &x : a.xyz)
                x = (float)(x * scale);
            INFO("scale " << scale << ", codec " << codec);
            std::vector<uint8_t> out;
            stm_encoder *enc;
            REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
            REQUIRE(stm_encoder_set_param(enc, STM_PARAM_CODEC, codec) == STM_OK);
            REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(),
                                         a.cell_types.data(), a.cell_offsets.data(),
                                         a.connectivity.data()) == STM_OK);
            REQUIRE(stm_encoder_open_callback(enc, stmtest::append_bytes, &out) == STM_OK);
            stm_status st = stm_encoder_push_frames(enc, a.xyz.data(), a.num_frames, nullptr);
            if (st == STM_OK)
                st = stm_encoder_finish(enc);
            const std::string detail = stm_encoder_error_detail(enc);
            stm_encoder_free(enc);
            INFO(detail);
            if (st != STM_OK) {
                // Refused, with a reason, and never for sizes the codec can code.
                REQUIRE(st == STM_ERROR_INVALID_ARGUMENT);
                REQUIRE(detail.find("scale them down") != std::string::npos);
                REQUIRE(scale >= 1e35);
                continue;
            }
            // Finished: it decodes, to finite values, at the default target.
            const auto back = stmtest::decode_all(out);
            for (float x : back)
                REQUIRE(std::isfinite(x));
            if (codec == STM_CODEC_TRAJECTORY)
                REQUIRE(stmtest::kg_error(a, back) <= 0.5 * (1 + 1e-4));
        }
    }
}

TEST_CASE("a header's vertex count the first segment cannot hold is corrupt at open",
          "[hostile][limits]")
{
    // Row 11: a small file claiming 2^30 vertices made callers allocate 12 GB per frame
    // before any segment was checked.
    const Animation a = stmtest::make_wave(6, 5, 10);
    auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                     {STM_PARAM_MODE, STM_MODE_LONG}});
    patch_u32(bytes, 20, 1u << 30);
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_ERROR_CORRUPT);
    REQUIRE(std::string(stm_decoder_error_detail(dec)).find("vertices cannot be coded") !=
            std::string::npos);
    REQUIRE(stm_decoder_num_vertices(dec) == 0);
    stm_decoder_free(dec);
}

TEST_CASE("segment times that disagree with the index are corrupt", "[hostile][container]")
{
    // Row 12: a SEGM chunk whose frame times differ from the index's was accepted.
    // Format 1.6 stores a segment's times as a list (times that are no progression) or
    // as a first time and a step: either way, changed, only the index can tell.
    const Animation a = stmtest::make_wave(6, 5, 10);
    for (int progression = 0; progression < 2; progression++) {
        INFO((progression ? "a progression" : "a list"));
        std::vector<double> times(a.num_frames);
        for (size_t f = 0; f < times.size(); f++)
            times[f] = progression ? (double)f : (double)f + 0.01 * (double)(f * f);
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                         {STM_PARAM_MODE, STM_MODE_LONG}},
                                     7, &times);
        // The SEGM chunk follows the CONN chunk; its times encoding is 32 bytes into its
        // body, then the list or the first time and the step.
        const size_t header = fuzz_get32(bytes.data() + 12);
        const size_t conn_body = fuzz_get32(bytes.data() + header + 8);
        const size_t segm = header + 24 + conn_body;
        REQUIRE(std::memcmp(bytes.data() + segm, "SEGM", 4) == 0);
        REQUIRE(fuzz_get32(bytes.data() + segm + 24 + 32) == (uint32_t)progression);
        const size_t at = segm + 24 + 40 + (progression ? 8 : 8 * 3);
        double t;
        std::memcpy(&t, bytes.data() + at, 8);
        REQUIRE(t == (progression ? 1.0 : times[3]));
        // Still increasing, so only the index can tell: time 3 of the list a little
        // later, or the step a little longer.
        t = progression ? 1.0 + 1.0 / 1024 : 3.5;
        std::memcpy(bytes.data() + at, &t, 8);
        fuzz_fix_crcs(bytes.data(), bytes.size());
        stm_decoder *dec;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        std::vector<float> frame(3 * (size_t)a.num_vertices);
        REQUIRE(stm_decoder_read_frame(dec, 0, frame.data()) == STM_ERROR_CORRUPT);
        REQUIRE(std::string(stm_decoder_error_detail(dec)).find("disagrees with the index") !=
                std::string::npos);
        REQUIRE(stm_decoder_segment_info(dec, 0, nullptr, nullptr, nullptr, nullptr, nullptr,
                                         nullptr) == STM_ERROR_CORRUPT);
        stm_decoder_free(dec);
    }
}
