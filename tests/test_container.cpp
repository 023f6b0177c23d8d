// The .stm container (docs/format.md): a damaged segment is reported by its CRC,
// foreign or newer streams are refused, and segments of several vertex groups decode
// every vertex from its group.  The exhaustive checks (a cut at every byte,
// every byte changed, a write failing at every call) are in test_robustness.cpp.
#include "test_support.hpp"

extern "C" {
#include "format/container.h"
#include "paper/payload_pca.h"
#include "paper/pca.h"
}

#include <catch2/catch.hpp>

#include <cstring>
#include <zlib.h>

using namespace stmtest;

namespace {

struct Opened {
    stm_status status;
    stm_decoder *dec;
};

Opened open(const std::vector<uint8_t> &bytes, size_t size)
{
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    stm_status st = stm_decoder_open_memory(dec, bytes.data(), size);
    return {st, dec};
}


struct Fixture {
    Animation a = make_wave(6, 5, 30);
    std::vector<uint8_t> bytes = encode(a, {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 8}});
    std::vector<float> all = decode_all(bytes);
};

}  // namespace

TEST_CASE("a flipped payload byte gives the corruption status", "[container]")
{
    Fixture fx;
    std::vector<uint8_t> bad = fx.bytes;
    bad[bad.size() / 2] ^= 1; // inside a segment chunk
    Opened o = open(bad, bad.size());
    REQUIRE(o.status == STM_OK);
    std::vector<float> out(fx.all.size());
    REQUIRE(stm_decoder_read_frames(o.dec, 0, fx.a.num_frames, out.data()) ==
            STM_ERROR_CORRUPT);
    REQUIRE(std::string(stm_decoder_error_detail(o.dec)).find("CRC") != std::string::npos);
    stm_decoder_free(o.dec);
}

TEST_CASE("foreign and newer streams are refused", "[container]")
{
    Fixture fx;
    SECTION("bad magic")
    {
        std::vector<uint8_t> bad = fx.bytes;
        bad[1] = 'X';
        Opened o = open(bad, bad.size());
        REQUIRE(o.status == STM_ERROR_CORRUPT);
        stm_decoder_free(o.dec);
    }
    SECTION("newer minor version")
    {
        std::vector<uint8_t> bad = fx.bytes;
        bad[10] = STM_FORMAT_VERSION_MINOR + 1;
        fix_header_crc(bad);
        Opened o = open(bad, bad.size());
        REQUIRE(o.status == STM_ERROR_UNSUPPORTED);
        stm_decoder_free(o.dec);
    }
    SECTION("other major version")
    {
        std::vector<uint8_t> bad = fx.bytes;
        bad[8] = STM_FORMAT_VERSION_MAJOR + 1;
        fix_header_crc(bad);
        Opened o = open(bad, bad.size());
        REQUIRE(o.status == STM_ERROR_UNSUPPORTED);
        stm_decoder_free(o.dec);
    }
    SECTION("empty stream")
    {
        Opened o = open(fx.bytes, 0);
        REQUIRE(o.status == STM_ERROR_TRUNCATED);
        stm_decoder_free(o.dec);
    }
    SECTION("a header that claims 2^31 vertices fails before decoding")
    {
        std::vector<uint8_t> bad = fx.bytes;
        bad[20] = 0;
        bad[21] = 0;
        bad[22] = 0;
        bad[23] = 0x80;
        fix_header_crc(bad);
        Opened o = open(bad, bad.size());
        // More than the 2^30 vertices any encoder writes: refused at open.
        REQUIRE(o.status == STM_ERROR_CORRUPT);
        REQUIRE(std::string(stm_decoder_error_detail(o.dec)).find("vertex") != std::string::npos);
        stm_decoder_free(o.dec);
    }
}

// White-box: a stream with several vertex groups per segment, written with the
// container and payload functions directly (the fixed-block segmenter only makes one
// group), read back through the public decoder: the layout the adaptive segmentation
// (Section 4.2) writes.
TEST_CASE("segments with several vertex groups decode every vertex from its group",
          "[container][groups]")
{
    Animation a = make_wave(7, 6, 12);
    const uint32_t V = a.num_vertices, G = 3;
    char detail[STM__DETAIL_SIZE] = "";
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    std::vector<uint8_t> bytes;
    stm__sink sink;
    stm__sink_init(&sink, &mem);
    stm__sink_open_callback(&sink, append_bytes, &bytes);
    stm__cells cells;
    REQUIRE(stm__cells_copy(&mem, &cells, V, a.cell_types.size(), a.cell_types.data(),
                            a.cell_offsets.data(), a.connectivity.data(), detail) == STM_OK);
    stm__params params;
    stm__params_defaults(&params);
    REQUIRE(stm__write_header(&sink, V, &cells, &params, 6, detail) == STM_OK);
    REQUIRE(stm__write_conn(&sink, &mem, &cells, 6, 0, detail) == STM_OK);

    // Two segments of 6 frames; labels differ between them.
    std::vector<stm__index_entry> index;
    std::vector<double> times;
    std::vector<std::vector<uint32_t>> labels_of(2, std::vector<uint32_t>(V));
    for (uint32_t s = 0; s < 2; s++) {
        std::vector<uint32_t> &labels = labels_of[s];
        std::vector<std::vector<uint32_t>> own(G);
        for (uint32_t v = 0; v < V; v++) {
            labels[v] = (v * (s + 1)) % G;
            own[labels[v]].push_back(v);
        }
        stm__frames_view view{a.frame(6 * s), 3 * (size_t)V, 6, V};
        std::vector<stm__pca_group> groups(G);
        std::vector<stm__group_desc> desc(G);
        for (uint32_t g = 0; g < G; g++) {
            // Fit on every vertex (a superset, as an eta-ring would be), store own rows.
            std::vector<uint32_t> all(V);
            for (uint32_t v = 0; v < V; v++)
                all[v] = v;
            REQUIRE(stm__pca_fit(&mem, &view, own[g].data(), (uint32_t)own[g].size(),
                                 all.data(), V, 1.0, &groups[g], detail) == STM_OK);
            desc[g] = {(uint32_t)own[g].size(), groups[g].k};
        }
        stm__buf payload;
        stm__buf_init(&payload, &mem);
        uint64_t raw = 0;
        REQUIRE(stm__payload_encode(&mem, STM_CODEC_PAPER, 0, groups.data(), nullptr, G, 6,
                                    &payload, &raw, detail) == STM_OK);
        stm__segment seg;
        std::memset(&seg, 0, sizeof(seg));
        seg.index = s;
        seg.codec = STM_CODEC_PAPER;
        seg.first_frame = 6 * s;
        seg.num_frames = 6;
        seg.seg_case = 2;
        seg.num_groups = G;
        seg.groups = desc.data();
        seg.payload_raw_size = raw;
        std::vector<double> seg_times = {0, 1, 2, 3, 4, 5};
        for (double &t : seg_times)
            t += 6 * s;
        times.insert(times.end(), seg_times.begin(), seg_times.end());
        uint64_t offset = sink.written;
        REQUIRE(stm__write_segment(&sink, &mem, &seg, seg_times.data(), V, labels.data(), 6,
                                   payload.data, payload.size, detail) == STM_OK);
        index.push_back({offset, sink.written - offset, 6 * (uint64_t)s, 6});
        stm__buf_free(&payload);
        for (auto &g : groups)
            stm__pca_group_free(&mem, &g);
    }
    REQUIRE(stm__write_index(&sink, &mem, index.data(), 2, times.data(), 12, detail) ==
            STM_OK);
    stm__cells_free(&mem, &cells);

    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_num_frames(dec) == 12);
    for (uint32_t s = 0; s < 2; s++) {
        uint32_t c, groups;
        REQUIRE(stm_decoder_segment_info(dec, s, nullptr, nullptr, nullptr, &c, nullptr,
                                         &groups) == STM_OK);
        REQUIRE(c == 2);
        REQUIRE(groups == G);
        std::vector<uint32_t> labels(V);
        REQUIRE(stm_decoder_segment_labels(dec, s, labels.data()) == STM_OK);
        REQUIRE(labels == labels_of[s]);
    }
    std::vector<float> out(a.xyz.size());
    REQUIRE(stm_decoder_read_frames(dec, 0, 12, out.data()) == STM_OK);
    double err = 0, diag = 0;
    REQUIRE(stm_metric_max_error(V, 12, a.xyz.data(), out.data(), &err, &diag) == STM_OK);
    // omega = 1 keeps every component: float precision only.
    CHECK(err <= 1e-5 * diag);
    // A single frame of a multi-group segment equals the batch decode.
    std::vector<float> one(3 * V);
    REQUIRE(stm_decoder_read_frame(dec, 8, one.data()) == STM_OK);
    CHECK(std::equal(one.begin(), one.end(), out.begin() + 8 * 3 * V));
    stm_decoder_free(dec);
}
