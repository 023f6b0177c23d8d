// The public API's contract: versions, statuses, parameters, argument checks and
// call order.  Compiling this file also checks that stm.h is valid C++.
#include "stm.h"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <sys/stat.h>
#include <unistd.h>

TEST_CASE("the linked library has the header's version", "[api]")
{
    REQUIRE(stm_version_number() == STM_VERSION_NUMBER);
    const std::string expect = std::to_string(STM_VERSION_MAJOR) + "." +
                               std::to_string(STM_VERSION_MINOR) + "." +
                               std::to_string(STM_VERSION_PATCH);
    REQUIRE(expect == stm_version_string());
}

TEST_CASE("every status has a distinct description", "[api]")
{
    const stm_status all[] = {STM_OK, STM_ERROR_INVALID_ARGUMENT, STM_ERROR_OUT_OF_MEMORY,
                              STM_ERROR_IO, STM_ERROR_CORRUPT, STM_ERROR_TRUNCATED,
                              STM_ERROR_UNSUPPORTED, STM_ERROR_BAD_STATE, STM_ERROR_NUMERIC};
    // The numbers are part of the ABI.
    REQUIRE(STM_ERROR_INVALID_ARGUMENT == 1);
    REQUIRE(STM_ERROR_CORRUPT == 4);
    REQUIRE(STM_ERROR_NUMERIC == 8);
    for (size_t i = 0; i < sizeof(all) / sizeof(all[0]); i++) {
        REQUIRE(stm_status_string(all[i]) != nullptr);
        for (size_t j = 0; j < i; j++)
            REQUIRE(std::string(stm_status_string(all[i])) != stm_status_string(all[j]));
    }
    REQUIRE(std::string(stm_status_string((stm_status)1000)) == "unknown status");
}

TEST_CASE("parameters have names bounds and the paper's defaults", "[api]")
{
    double lo, hi, def;
    REQUIRE(stm_param_bounds(STM_PARAM_OMEGA, &lo, &hi, &def) == STM_OK);
    REQUIRE(def == 0.99);
    REQUIRE(hi == 1.0);
    REQUIRE(stm_param_bounds(STM_PARAM_W, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == 5);
    REQUIRE(stm_param_bounds(STM_PARAM_GAMMA_INIT, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == 20);
    REQUIRE(stm_param_bounds(STM_PARAM_GAMMA_MAX, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == 50);
    REQUIRE(stm_param_bounds(STM_PARAM_GROUPS, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == 4);
    REQUIRE(stm_param_bounds(STM_PARAM_RHO, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == 0.2);
    REQUIRE(stm_param_bounds(STM_PARAM_ETA, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == 2);
    REQUIRE(stm_param_bounds((stm_param)999, &lo, &hi, &def) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_param_name(STM_PARAM_GAMMA_MAX)) == "gamma_max");
    REQUIRE(stm_param_name((stm_param)999) == nullptr);
}

TEST_CASE("free of NULL is a no-op and create rejects NULL", "[api]")
{
    stm_encoder_free(nullptr);
    stm_decoder_free(nullptr);
    REQUIRE(stm_encoder_create(nullptr, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_decoder_create(nullptr, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(nullptr)) == "");
}

TEST_CASE("set_param rejects values outside the bounds", "[api]")
{
    stm_encoder *enc;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_OMEGA, 1.5) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("omega") != std::string::npos);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_OMEGA, NAN) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, 2.5) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_QUANT_BITS, 4) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_QUANT_BITS, 25) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_param(enc, (stm_param)999, 1) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 3) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 0) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 1) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_QUANT_BITS, 16) == STM_OK);
    double v = 0;
    REQUIRE(stm_encoder_get_param(enc, STM_PARAM_QUANT_BITS, &v) == STM_OK);
    REQUIRE(v == 16);
    stm_encoder_free(enc);
}

TEST_CASE("set_mesh rejects bad cells with invalid argument", "[api]")
{
    stm_encoder *enc;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    const uint32_t tri_out_of_range[3] = {0, 1, 3};
    REQUIRE(stm_encoder_set_triangles(enc, 3, 1, tri_out_of_range) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("vertex 3") != std::string::npos);
    REQUIRE(stm_encoder_set_triangles(enc, 0, 0, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    const uint8_t bad_type[1] = {42};
    const uint32_t offsets[2] = {0, 3}, pts[3] = {0, 1, 2};
    REQUIRE(stm_encoder_set_mesh(enc, 3, 1, bad_type, offsets, pts) ==
            STM_ERROR_INVALID_ARGUMENT);
    const uint8_t tetra[1] = {STM_CELL_TETRA};
    REQUIRE(stm_encoder_set_mesh(enc, 3, 1, tetra, offsets, pts) ==
            STM_ERROR_INVALID_ARGUMENT);
    const uint32_t bad_offsets[2] = {1, 3};
    REQUIRE(stm_encoder_set_mesh(enc, 3, 1, nullptr, bad_offsets, pts) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_mesh(enc, 3, 1, nullptr, offsets, pts) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, 3, 1, nullptr, offsets, pts) == STM_ERROR_BAD_STATE);
    stm_encoder_free(enc);
}

TEST_CASE("calls out of order give bad state", "[api]")
{
    stm_encoder *enc;
    const float frame[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t tri[3] = {0, 1, 2};
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, frame, 1, nullptr) == STM_ERROR_BAD_STATE);
    REQUIRE(stm_encoder_open_callback(enc, [](void *, const void *, size_t) { return 0; },
                                      nullptr) == STM_ERROR_BAD_STATE);
    REQUIRE(stm_encoder_set_triangles(enc, 3, 1, tri) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_ERROR_BAD_STATE);
    REQUIRE(stm_encoder_open_callback(enc, [](void *, const void *, size_t) { return 0; },
                                      nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_OMEGA, 0.9) == STM_ERROR_BAD_STATE);
    REQUIRE(stm_encoder_finish(enc) == STM_ERROR_BAD_STATE); // no frame yet
    REQUIRE(stm_encoder_push_frames(enc, frame, 1, nullptr) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, frame, 1, nullptr) == STM_ERROR_BAD_STATE);
    stm_encoder_free(enc);

    stm_decoder *dec;
    float out[9];
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_read_frame(dec, 0, out) == STM_ERROR_BAD_STATE);
    REQUIRE(stm_decoder_num_frames(dec) == 0);
    stm_decoder_free(dec);
}

TEST_CASE("non-finite coordinates and non-increasing times are rejected", "[api]")
{
    stm_encoder *enc;
    float frames[18] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t tri[3] = {0, 1, 2};
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_triangles(enc, 3, 1, tri) == STM_OK);
    REQUIRE(stm_encoder_open_callback(enc, [](void *, const void *, size_t) { return 0; },
                                      nullptr) == STM_OK);
    frames[13] = NAN;
    REQUIRE(stm_encoder_push_frames(enc, frames, 2, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("frame 1") != std::string::npos);
    REQUIRE(stm_encoder_frames_pushed(enc) == 0); // nothing of the batch was kept
    frames[13] = INFINITY;
    REQUIRE(stm_encoder_push_frames(enc, frames, 2, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    frames[13] = 0;
    const double times[2] = {1.0, 1.0};
    REQUIRE(stm_encoder_push_frames(enc, frames, 2, times) == STM_ERROR_INVALID_ARGUMENT);
    const double later[2] = {10.0, 20.0};
    REQUIRE(stm_encoder_push_frames(enc, frames, 2, later) == STM_OK);
    // Without times the next frame would get time 2, before 20: refused, and the
    // encoder stays usable.
    REQUIRE(stm_encoder_push_frames(enc, frames, 1, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    const double next[1] = {21.0};
    REQUIRE(stm_encoder_push_frames(enc, frames, 1, next) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    stm_encoder_free(enc);
}

TEST_CASE("decoder reports its stream's facts", "[api]")
{
    auto a = stmtest::make_wave(9, 7, 30);
    std::vector<double> times(a.num_frames);
    for (size_t i = 0; i < times.size(); i++)
        times[i] = 0.5 + i / 24.0;
    auto bytes = stmtest::encode(
        a, {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 8}, {STM_PARAM_OMEGA, 0.999}}, 5,
        &times);
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_is_truncated(dec) == 0);
    // Every file is written as format 1.6 (0.9.0: times stored as a progression when
    // they are one); 1.0 to 1.5 files still read (test_golden.cpp).
    REQUIRE(stm_decoder_format_version(dec) == STM_FORMAT_VERSION_MAJOR * 256 + 6);
    REQUIRE(stm_decoder_num_vertices(dec) == a.num_vertices);
    REQUIRE(stm_decoder_num_frames(dec) == a.num_frames);
    REQUIRE(stm_decoder_num_cells(dec) == a.cell_types.size());
    REQUIRE(stm_decoder_connectivity_size(dec) == a.connectivity.size());
    std::vector<uint8_t> types(a.cell_types.size());
    std::vector<uint32_t> offsets(a.cell_offsets.size()), conn(a.connectivity.size());
    REQUIRE(stm_decoder_get_cells(dec, types.data(), offsets.data(), conn.data()) == STM_OK);
    REQUIRE(types == a.cell_types);
    REQUIRE(offsets == a.cell_offsets);
    REQUIRE(conn == a.connectivity);
    std::vector<double> got(a.num_frames);
    REQUIRE(stm_decoder_get_times(dec, got.data()) == STM_OK);
    REQUIRE(got == times);
    double omega = 0;
    REQUIRE(stm_decoder_get_param(dec, STM_PARAM_OMEGA, &omega) == STM_OK);
    REQUIRE(omega == 0.999);
    // 30 frames in blocks of 8: 8 + 8 + 8 + 6.
    REQUIRE(stm_decoder_num_segments(dec) == 4);
    uint64_t first = 0, bytes_total = 0;
    for (uint32_t s = 0; s < 4; s++) {
        uint64_t f, b;
        uint32_t n, c, codec, groups, verts, comps;
        REQUIRE(stm_decoder_segment_info(dec, s, &f, &n, &b, &c, &codec, &groups) == STM_OK);
        REQUIRE(f == first);
        REQUIRE(n == (s < 3 ? 8u : 6u));
        REQUIRE(c == 0);
        REQUIRE(codec == 1);
        REQUIRE(groups == 1);
        REQUIRE(stm_decoder_segment_group(dec, s, 0, &verts, &comps) == STM_OK);
        REQUIRE(verts == a.num_vertices);
        REQUIRE(comps >= 1);
        REQUIRE(comps <= n);
        REQUIRE(stm_decoder_segment_group(dec, s, 1, &verts, &comps) ==
                STM_ERROR_INVALID_ARGUMENT);
        std::vector<uint32_t> labels(a.num_vertices, 7);
        REQUIRE(stm_decoder_segment_labels(dec, s, labels.data()) == STM_OK);
        REQUIRE(labels == std::vector<uint32_t>(a.num_vertices, 0));
        first += n;
        bytes_total += b;
    }
    REQUIRE(bytes_total < bytes.size());
    // Header + connectivity + segments + index + trailer make up the stream.
    const uint64_t conn_bytes = stm_decoder_connectivity_bytes(dec);
    REQUIRE(conn_bytes > 24);
    // The paper's codec stores the cells deflated: CONN encoding 1.
    REQUIRE(stm_decoder_connectivity_encoding(dec) == 1u);
    REQUIRE(stm_decoder_connectivity_encoding(nullptr) == 0u);
    REQUIRE(conn_bytes + bytes_total < bytes.size());
    REQUIRE(stm_decoder_segment_info(dec, 4, nullptr, nullptr, nullptr, nullptr, nullptr,
                                     nullptr) == STM_ERROR_INVALID_ARGUMENT);
    std::vector<float> frame(3 * a.num_vertices);
    REQUIRE(stm_decoder_read_frame(dec, a.num_frames, frame.data()) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_decoder_read_frames(dec, 25, 6, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    stm_decoder_free(dec);
}

TEST_CASE("a custom allocator sees every allocation and every free", "[api]")
{
    struct Counter {
        long live = 0, total = 0;
    } counter;
    stm_allocator alloc;
    alloc.opaque = &counter;
    alloc.alloc = [](void *o, size_t n) -> void * {
        auto *c = static_cast<Counter *>(o);
        c->live++;
        c->total++;
        return std::malloc(n);
    };
    alloc.free = [](void *o, void *p) {
        if (p)
            static_cast<Counter *>(o)->live--;
        std::free(p);
    };
    auto a = stmtest::make_wave(6, 6, 20);
    std::vector<uint8_t> out;
    stm_encoder *enc;
    REQUIRE(stm_encoder_create(&enc, &alloc) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    REQUIRE(stm_encoder_open_callback(
                enc,
                [](void *o, const void *d, size_t n) {
                    auto *v = static_cast<std::vector<uint8_t> *>(o);
                    v->insert(v->end(), (const uint8_t *)d, (const uint8_t *)d + n);
                    return 0;
                },
                &out) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, a.xyz.data(), a.num_frames, nullptr) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    stm_encoder_free(enc);
    REQUIRE(counter.total > 0);
    REQUIRE(counter.live == 0);
    stm_decoder *dec;
    counter.total = 0;
    REQUIRE(stm_decoder_create(&dec, &alloc) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, out.data(), out.size()) == STM_OK);
    std::vector<float> frames(a.xyz.size());
    REQUIRE(stm_decoder_read_frames(dec, 0, a.num_frames, frames.data()) == STM_OK);
    stm_decoder_free(dec);
    REQUIRE(counter.total > 0);
    REQUIRE(counter.live == 0);
}

TEST_CASE("segment_of_frame maps every frame to the segment segment_info describes",
          "[api]")
{
    auto a = stmtest::make_wave(9, 7, 53);
    auto bytes = stmtest::encode(a, {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 8}});
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    uint32_t s = 0;
    CHECK(stm_decoder_segment_of_frame(dec, 0, &s, nullptr, nullptr) == STM_ERROR_BAD_STATE);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    for (uint64_t f = 0; f < a.num_frames; f++) {
        uint64_t first = 0, info_first = 0;
        uint32_t n = 0, info_n = 0;
        REQUIRE(stm_decoder_segment_of_frame(dec, f, &s, &first, &n) == STM_OK);
        CHECK(s == f / 8);
        REQUIRE(stm_decoder_segment_info(dec, s, &info_first, &info_n, nullptr, nullptr,
                                         nullptr, nullptr) == STM_OK);
        CHECK(first == info_first);
        CHECK(n == info_n);
        CHECK(first <= f);
        CHECK(f < first + n);
    }
    CHECK(stm_decoder_segment_of_frame(dec, a.num_frames, &s, nullptr, nullptr) ==
          STM_ERROR_INVALID_ARGUMENT);
    CHECK(stm_decoder_segment_of_frame(dec, 0, nullptr, nullptr, nullptr) ==
          STM_ERROR_INVALID_ARGUMENT);
    CHECK(stm_decoder_segment_of_frame(nullptr, 0, &s, nullptr, nullptr) ==
          STM_ERROR_INVALID_ARGUMENT);
    stm_decoder_free(dec);
}

TEST_CASE("encoding to a path leaves only a complete file", "[api]")
{
    auto a = stmtest::make_wave(5, 5, 12);
    const std::string path = "test_api_output.stm";
    std::remove(path.c_str());
    stm_encoder *enc;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 0) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, 4) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    REQUIRE(stm_encoder_open_file(enc, path.c_str()) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, a.xyz.data(), 9, nullptr) == STM_OK);
    // Two segments are written, but nothing exists under the final name yet: they are
    // in the temporary file the encoder names, PATH.XXXXXXXX.partial.
    REQUIRE(std::fopen(path.c_str(), "rb") == nullptr);
    const char *temporary = stm_encoder_temporary_path(enc);
    REQUIRE(temporary != nullptr);
    const std::string partial_name = temporary;
    REQUIRE(partial_name.compare(0, path.size() + 1, path + ".") == 0);
    REQUIRE(partial_name.size() == path.size() + 1 + 8 + 8);
    REQUIRE(stmtest::partial_files(path) == std::vector<std::string>{partial_name});
    FILE *partial = std::fopen(partial_name.c_str(), "rb");
    REQUIRE(partial != nullptr);
    std::fclose(partial);
    SECTION("finish renames it into place")
    {
        REQUIRE(stm_encoder_push_frames(enc, a.frame(9), 3, nullptr) == STM_OK);
        REQUIRE(stm_encoder_finish(enc) == STM_OK);
        REQUIRE(stm_encoder_temporary_path(enc) == nullptr);
        stm_encoder_free(enc);
        REQUIRE(stmtest::partial_files(path).empty());
        stm_decoder *dec;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_file(dec, path.c_str()) == STM_OK);
        REQUIRE(stm_decoder_num_frames(dec) == 12);
        stm_decoder_free(dec);
    }
    SECTION("free without finish removes the partial file")
    {
        stm_encoder_free(enc);
        REQUIRE(stmtest::partial_files(path).empty());
        REQUIRE(std::fopen(path.c_str(), "rb") == nullptr);
    }
    std::remove(path.c_str());
}

TEST_CASE("opening a missing file gives an IO error with the path", "[api]")
{
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_file(dec, "/nonexistent/x.stm") == STM_ERROR_IO);
    REQUIRE(std::string(stm_decoder_error_detail(dec)).find("/nonexistent/x.stm") !=
            std::string::npos);
    stm_decoder_free(dec);
    stm_encoder *enc;
    const uint32_t tri[3] = {0, 1, 2};
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_triangles(enc, 3, 1, tri) == STM_OK);
    REQUIRE(stm_encoder_open_file(enc, "/nonexistent/dir/x.stm") == STM_ERROR_IO);
    stm_encoder_free(enc);
}

TEST_CASE("codecs and modes have the names the tools use", "[api]")
{
    // The numbers are part of the ABI and of the file format (the SEGM codec id).
    REQUIRE(STM_CODEC_PAPER == 1);
    REQUIRE(STM_CODEC_QUANTIZED == 2);
    REQUIRE(STM_CODEC_TRAJECTORY == 3);
    REQUIRE(STM_MODE_FIXED == 0);
    REQUIRE(STM_MODE_ADAPTIVE == 1);
    REQUIRE(STM_MODE_LONG == 2);
    REQUIRE(std::string(stm_codec_name(STM_CODEC_PAPER)) == "paper");
    REQUIRE(std::string(stm_codec_name(STM_CODEC_QUANTIZED)) == "quantized");
    REQUIRE(std::string(stm_codec_name(STM_CODEC_TRAJECTORY)) == "trajectory");
    REQUIRE(stm_codec_name((stm_codec)0) == nullptr);
    REQUIRE(stm_codec_name((stm_codec)4) == nullptr);
    REQUIRE(std::string(stm_mode_name(STM_MODE_FIXED)) == "fixed");
    REQUIRE(std::string(stm_mode_name(STM_MODE_ADAPTIVE)) == "adaptive");
    REQUIRE(std::string(stm_mode_name(STM_MODE_LONG)) == "long");
    REQUIRE(stm_mode_name((stm_mode)3) == nullptr);
    // The defaults are spelled with the enums.
    double def;
    REQUIRE(stm_param_bounds(STM_PARAM_CODEC, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == STM_CODEC_TRAJECTORY);
    REQUIRE(stm_param_bounds(STM_PARAM_MODE, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == STM_MODE_LONG);
}

TEST_CASE("the stable parameters are enumerated in id order", "[api]")
{
    const unsigned n = stm_param_count();
    REQUIRE(n == 26);
    int last = 0;
    for (unsigned i = 0; i < n; i++) {
        const stm_param p = stm_param_at(i);
        INFO("index " << i);
        REQUIRE((int)p > last);
        last = (int)p;
        REQUIRE(stm_param_name(p) != nullptr);
        REQUIRE(stm_param_bounds(p, nullptr, nullptr, nullptr) == STM_OK);
    }
    REQUIRE(stm_param_at(0) == STM_PARAM_MODE);
    REQUIRE(stm_param_at(n - 1) == STM_PARAM_REORDER);
    REQUIRE((int)stm_param_at(n) == 0);
    // Every id a caller could probe before enumeration existed is either enumerated
    // or unknown; the experimental ones are known but not enumerated.
    unsigned known = 0;
    for (int id = 1; id < 4096; id++)
        if (stm_param_name((stm_param)id) != nullptr)
            known++;
    REQUIRE(known == n + 3);
    REQUIRE(std::string(stm_param_name((stm_param)1001)) == "experimental_keep_factor");
    REQUIRE(std::string(stm_param_name((stm_param)1002)) == "experimental_max_groups");
    REQUIRE(std::string(stm_param_name((stm_param)1003)) == "experimental_basis_step_factor");
}

TEST_CASE("stm_probe recognises the start of a stream", "[api]")
{
    const auto a = stmtest::make_wave(4, 4, 3);
    const auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY}});
    unsigned version = 0;
    REQUIRE(stm_probe(bytes.data(), bytes.size(), &version) == STM_OK);
    // Codec 3: its entropy model 1, format 1.8 (0.12.0), with or without arrays.
    REQUIRE(version == 256u * STM_FORMAT_VERSION_MAJOR + 8);
    REQUIRE(stm_probe(bytes.data(), STM_PROBE_BYTES, nullptr) == STM_OK);
    // Cut short: a prefix of the magic is "truncated", any other start "corrupt".
    REQUIRE(stm_probe(bytes.data(), 5, nullptr) == STM_ERROR_TRUNCATED);
    REQUIRE(stm_probe(bytes.data(), STM_PROBE_BYTES - 1, nullptr) == STM_ERROR_TRUNCATED);
    REQUIRE(stm_probe(bytes.data(), 0, nullptr) == STM_ERROR_TRUNCATED);
    std::vector<uint8_t> other(bytes.begin(), bytes.begin() + 16);
    other[3] = 'X';
    REQUIRE(stm_probe(other.data(), other.size(), nullptr) == STM_ERROR_CORRUPT);
    REQUIRE(stm_probe("PK\x03\x04", 4, nullptr) == STM_ERROR_CORRUPT);
    // A newer version: recognised, not readable.
    other = std::vector<uint8_t>(bytes.begin(), bytes.begin() + 16);
    other[10] = (uint8_t)(STM_FORMAT_VERSION_MINOR + 1);
    REQUIRE(stm_probe(other.data(), other.size(), &version) == STM_ERROR_UNSUPPORTED);
    REQUIRE(version == 256u * STM_FORMAT_VERSION_MAJOR + STM_FORMAT_VERSION_MINOR + 1);
    other[8] = (uint8_t)(STM_FORMAT_VERSION_MAJOR + 1);
    REQUIRE(stm_probe(other.data(), other.size(), nullptr) == STM_ERROR_UNSUPPORTED);
    REQUIRE(stm_probe(nullptr, 12, nullptr) == STM_ERROR_INVALID_ARGUMENT);
}

TEST_CASE("the bounding box merges batches and gives the metrics' diagonal", "[api]")
{
    const auto a = stmtest::make_wave(6, 5, 20);
    const uint32_t V = a.num_vertices;
    double diag_all = 0, err = 0, diag_metric = 0;
    REQUIRE(stm_metric_bbox_diagonal(V, a.num_frames, a.xyz.data(), &diag_all) == STM_OK);
    REQUIRE(stm_metric_max_error(V, a.num_frames, a.xyz.data(), a.xyz.data(), &err,
                                 &diag_metric) == STM_OK);
    REQUIRE(err == 0);
    REQUIRE(diag_all == diag_metric);
    REQUIRE(diag_all > 0);
    // In batches of 7 frames, with an empty call in the middle.
    double box[6] = {HUGE_VAL, HUGE_VAL, HUGE_VAL, -HUGE_VAL, -HUGE_VAL, -HUGE_VAL}, d = -1;
    REQUIRE(stm_metric_bbox(V, 0, nullptr, box, &d) == STM_OK);
    REQUIRE(d == 0); // still empty
    for (uint64_t f = 0; f < a.num_frames; f += 7) {
        const uint64_t n = std::min<uint64_t>(7, a.num_frames - f);
        REQUIRE(stm_metric_bbox(V, n, a.frame(f), box, &d) == STM_OK);
    }
    REQUIRE(d == diag_all);
    for (int k = 0; k < 3; k++)
        REQUIRE(box[k] <= box[3 + k]);
    // The box of every point, not of every frame's first point.
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (size_t i = 0; i < a.xyz.size(); i += 3) {
        lo = std::min(lo, (double)a.xyz[i]);
        hi = std::max(hi, (double)a.xyz[i]);
    }
    REQUIRE(box[0] == lo);
    REQUIRE(box[3] == hi);
    // Bad input.
    std::vector<float> bad(a.xyz.begin(), a.xyz.begin() + 3 * V);
    bad[4] = NAN;
    REQUIRE(stm_metric_bbox(V, 1, bad.data(), box, &d) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_metric_bbox(0, 1, a.xyz.data(), box, &d) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_metric_bbox(V, 1, a.xyz.data(), nullptr, &d) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_metric_bbox_diagonal(V, 0, a.xyz.data(), &d) == STM_ERROR_INVALID_ARGUMENT);
}

TEST_CASE("parameters after format 1.1 are recorded only when set", "[api]")
{
    const auto a = stmtest::make_wave(6, 5, 12);
    const stmtest::Params p = {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                               {STM_PARAM_MODE, STM_MODE_LONG}};
    stmtest::Params q = p;
    q.push_back({STM_PARAM_REFERENCE_EXTENT, 2.5});
    const auto plain = stmtest::encode(a, p);
    const auto with = stmtest::encode(a, q);
    // One more recorded parameter: 16 header bytes, the rest the same size.
    REQUIRE(with.size() == plain.size() + 16);
    for (const auto *bytes : {&plain, &with}) {
        stm_decoder *dec;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes->data(), bytes->size()) == STM_OK);
        double v = -1;
        REQUIRE(stm_decoder_get_param(dec, STM_PARAM_REFERENCE_EXTENT, &v) == STM_OK);
        REQUIRE(v == (bytes == &plain ? 0.0 : 2.5));
        // Older parameters are always recorded; the thread count never.
        REQUIRE(stm_decoder_get_param(dec, STM_PARAM_OMEGA, &v) == STM_OK);
        REQUIRE(stm_decoder_get_param(dec, STM_PARAM_THREADS, &v) == STM_ERROR_INVALID_ARGUMENT);
        stm_decoder_free(dec);
    }
}

namespace {
// Counts the bytes allocated through it (frees are not subtracted).
struct CountingAlloc {
    size_t bytes = 0;
    stm_allocator hooks{};
    CountingAlloc()
    {
        hooks.alloc = [](void *o, size_t n) -> void * {
            static_cast<CountingAlloc *>(o)->bytes += n;
            return std::malloc(n);
        };
        hooks.free = [](void *, void *p) { std::free(p); };
        hooks.opaque = this;
    }
};
} // namespace

TEST_CASE("segment queries read a segment's header, never its payload", "[api]")
{
    // A segment whose payload codec is unknown: its facts are readable, its frames not.
    {
        const auto bytes =
            stmtest::read_file(std::string(STM_TEST_DATA_DIR) + "/bad-segment-unknown-codec.stm");
        stm_decoder *dec;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        uint32_t codec = 0, groups = 0, nv = 0;
        REQUIRE(stm_decoder_segment_info(dec, 0, nullptr, nullptr, nullptr, nullptr, &codec,
                                         &groups) == STM_OK);
        REQUIRE(stm_codec_name((stm_codec)codec) == nullptr);
        REQUIRE(stm_decoder_segment_group(dec, 0, 0, &nv, nullptr) == STM_OK);
        REQUIRE(nv > 0);
        std::vector<float> frame(3 * (size_t)stm_decoder_num_vertices(dec));
        REQUIRE(stm_decoder_read_frame(dec, 0, frame.data()) == STM_ERROR_UNSUPPORTED);
        stm_decoder_free(dec);
    }
    // What the queries allocate is the chunk and the labels, far less than a decode.
    const auto a = stmtest::load_dataset("samba", 60);
    const auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                                           {STM_PARAM_MODE, STM_MODE_LONG}});
    CountingAlloc count;
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, &count.hooks) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    const size_t at_open = count.bytes;
    uint32_t groups = 0;
    std::vector<uint32_t> labels(a.num_vertices);
    REQUIRE(stm_decoder_segment_info(dec, 0, nullptr, nullptr, nullptr, nullptr, nullptr,
                                     &groups) == STM_OK);
    for (uint32_t g = 0; g < groups; g++)
        REQUIRE(stm_decoder_segment_group(dec, 0, g, nullptr, nullptr) == STM_OK);
    REQUIRE(stm_decoder_segment_labels(dec, 0, labels.data()) == STM_OK);
    const size_t queries = count.bytes - at_open;
    std::vector<float> frame(3 * (size_t)a.num_vertices);
    REQUIRE(stm_decoder_read_frame(dec, 0, frame.data()) == STM_OK);
    const size_t decode = count.bytes - at_open - queries;
    INFO("queries " << queries << " bytes, decode " << decode << " bytes, file "
                    << bytes.size());
    REQUIRE(queries <= bytes.size() + 8 * (size_t)a.num_vertices + 65536);
    REQUIRE(4 * queries < decode);
    // A query after the decode keeps the decoded segment: reading another of its
    // frames allocates nothing.
    const size_t before = count.bytes;
    REQUIRE(stm_decoder_segment_info(dec, 0, nullptr, nullptr, nullptr, nullptr, nullptr,
                                     nullptr) == STM_OK);
    REQUIRE(stm_decoder_read_frame(dec, 1, frame.data()) == STM_OK);
    REQUIRE(count.bytes == before);
    stm_decoder_free(dec);
}

TEST_CASE("two encoders writing one path never touch each other's file", "[api]")
{
    const auto a = stmtest::make_wave(5, 4, 12);
    const std::string path = "stm_test_two_writers.stm";
    std::remove(path.c_str());
    auto start = [&](stm_encoder **enc) {
        REQUIRE(stm_encoder_create(enc, nullptr) == STM_OK);
        REQUIRE(stm_encoder_set_param(*enc, STM_PARAM_MODE, STM_MODE_FIXED) == STM_OK);
        REQUIRE(stm_encoder_set_param(*enc, STM_PARAM_BLOCK_FRAMES, 4) == STM_OK);
        REQUIRE(stm_encoder_set_mesh(*enc, a.num_vertices, a.cell_types.size(),
                                     a.cell_types.data(), a.cell_offsets.data(),
                                     a.connectivity.data()) == STM_OK);
        REQUIRE(stm_encoder_open_file(*enc, path.c_str()) == STM_OK);
        REQUIRE(stm_encoder_push_frames(*enc, a.xyz.data(), 6, nullptr) == STM_OK);
    };
    stm_encoder *first, *second;
    start(&first);
    start(&second);
    const std::string t1 = stm_encoder_temporary_path(first);
    const std::string t2 = stm_encoder_temporary_path(second);
    REQUIRE(t1 != t2);
    REQUIRE(stmtest::partial_files(path).size() == 2);
    // The second gives up: only its own temporary file goes.
    stm_encoder_free(second);
    REQUIRE(stmtest::partial_files(path) == std::vector<std::string>{t1});
    REQUIRE(stm_encoder_push_frames(first, a.frame(6), 6, nullptr) == STM_OK);
    REQUIRE(stm_encoder_finish(first) == STM_OK);
    stm_encoder_free(first);
    REQUIRE(stmtest::partial_files(path).empty());
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_file(dec, path.c_str()) == STM_OK);
    REQUIRE(stm_decoder_num_frames(dec) == 12);
    REQUIRE(stm_decoder_is_truncated(dec) == 0);
    stm_decoder_free(dec);
    std::remove(path.c_str());
}

TEST_CASE("a symbolic link at the output path is replaced, its target untouched", "[api]")
{
    const auto a = stmtest::make_wave(5, 4, 6);
    const std::string path = "stm_test_link.stm", victim = "stm_test_link_victim.txt";
    std::remove(path.c_str());
    {
        FILE *f = std::fopen(victim.c_str(), "wb");
        REQUIRE(f);
        std::fputs("precious", f);
        std::fclose(f);
    }
    REQUIRE(symlink(victim.c_str(), path.c_str()) == 0);
    stm_encoder *enc;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    REQUIRE(stm_encoder_open_file(enc, path.c_str()) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, a.xyz.data(), 6, nullptr) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    stm_encoder_free(enc);
    struct stat info;
    REQUIRE(lstat(path.c_str(), &info) == 0);
    REQUIRE(S_ISREG(info.st_mode));
    const auto kept = stmtest::read_file(victim);
    REQUIRE(std::string(kept.begin(), kept.end()) == "precious");
    std::remove(path.c_str());
    std::remove(victim.c_str());
}
