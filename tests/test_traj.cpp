// Codec 3, the trajectory codec (docs/codec.md): what it promises.  The rate control
// meets its KG and STED targets, the error-bounded mode bounds every coordinate,
// the decoder's integers equal the encoder's, frames read alone equal frames read in
// a batch, and threads and batches do not change the file.  White-box: the k-means
// of the vertex trajectories that makes its vertex groups (traj_groups.c).
#include "stm.h"

#include "test_support.hpp"
extern "C" {
#include "traj/traj.h"
}

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

using stmtest::Animation;
using stmtest::Params;

namespace {

double max_abs_error(const Animation &a, const std::vector<float> &b)
{
    double m = 0;
    for (size_t i = 0; i < a.xyz.size(); i++)
        m = std::max(m, std::fabs((double)a.xyz[i] - (double)b[i]));
    return m;
}

double diagonal(const Animation &a)
{
    double d = 0;
    REQUIRE(stm_metric_bbox_diagonal(a.num_vertices, a.num_frames, a.xyz.data(), &d) == STM_OK);
    return d;
}

double first_frame_diagonal(const Animation &a)
{
    double d = 0;
    REQUIRE(stm_metric_bbox_diagonal(a.num_vertices, 1, a.xyz.data(), &d) == STM_OK);
    return d;
}

double sted(const Animation &a, const std::vector<float> &b)
{
    double s = -1;
    REQUIRE(stm_metric_sted(a.num_vertices, a.num_frames, a.xyz.data(), b.data(),
                            a.cell_types.size(), a.cell_types.data(), a.cell_offsets.data(),
                            a.connectivity.data(), nullptr, &s, nullptr, nullptr) == STM_OK);
    return s;
}

uint32_t segment_codec(const std::vector<uint8_t> &bytes, uint32_t s)
{
    stm_decoder *dec;
    uint32_t codec = 0;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_segment_info(dec, s, nullptr, nullptr, nullptr, nullptr, &codec,
                                     nullptr) == STM_OK);
    // Codec 3's files are 1.8 (0.12.0: its entropy model 1), the paper codecs' 1.6
    // (0.9.0).
    const unsigned version = stm_decoder_format_version(dec);
    REQUIRE(version == (codec == 3 ? 256u + 8u : 256u + 6u));
    stm_decoder_free(dec);
    return codec;
}

} // namespace

TEST_CASE("the predictions' rounded division by a reciprocal equals the hardware's",
          "[traj]")
{
    /* stm__div_u32 multiplies by a table for divisors 2..63: every divisor, at the ends
     * of the range, around every multiple near them and at random dividends. */
    std::mt19937_64 rng(7);
    for (uint32_t d = 1; d < 80; d++) {
        std::vector<uint32_t> xs = {0u, 1u, d - 1u, d, d + 1u, UINT32_MAX, UINT32_MAX - 1u,
                                    UINT32_MAX / d * d, UINT32_MAX / d * d - 1u,
                                    0x80000000u, 0x7FFFFFFFu};
        for (int k = 0; k < 20000; k++)
            xs.push_back((uint32_t)rng());
        for (uint32_t x : xs)
            if (stm__div_u32(x, d) != x / d)
                FAIL("x " << x << " d " << d);
        for (int k = 0; k < 2000; k++) {
            const int64_t s = (int64_t)(rng() % (1ull << 32)) - ((int64_t)1 << 31) + 1;
            const int64_t want = s >= 0 ? (s + d / 2) / d : -((-s + (int64_t)(d / 2)) / d);
            if (stm__round_div(s, d) != want)
                FAIL("s " << s << " d " << d);
        }
    }
    SUCCEED();
}

TEST_CASE("codec 3 meets its KG target on every shared data set", "[traj]")
{
    for (const std::string &name : stmtest::dataset_names()) {
        const Animation a = stmtest::load_dataset(name, 120);
        for (double target : {1.0, 0.5, 0.1}) {
            INFO(name << ", target KG " << target << " %");
            auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_MODE, 2},
                                             {STM_PARAM_TARGET_KG, target}},
                                         50);
            REQUIRE(segment_codec(bytes, 0) == 3);
            auto back = stmtest::decode_all(bytes);
            const double kg = stmtest::kg_error(a, back);
            INFO("KG " << kg << " %, " << bytes.size() << " bytes");
            // The search works on the exact error of the decoded integers; float32
            // rounding of the reconstruction is far below 1e-4 of the target.
            REQUIRE(kg <= target * (1 + 1e-4));
            // ... and it does not waste bits: the coarsest step within 5 % below.
            REQUIRE(kg >= 0.85 * target);
        }
    }
}

TEST_CASE("codec 3 spends fewer bits on a looser target", "[traj]")
{
    const Animation a = stmtest::load_dataset("robot-dance");
    size_t last = 0;
    for (double target : {0.05, 0.2, 1.0, 4.0}) {
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_TARGET_KG, target}});
        INFO("target " << target << ": " << bytes.size() << " bytes");
        if (last)
            REQUIRE(bytes.size() < last);
        last = bytes.size();
    }
}

TEST_CASE("the error-bounded mode bounds every coordinate", "[traj]")
{
    for (const char *name : {"bone", "robot-dance", "vellum-cloth"}) {
        const Animation a = stmtest::load_dataset(name, 90);
        const double diag = diagonal(a);
        for (double rel : {1e-2, 1e-3, 1e-4}) {
            const double E = rel * diag;
            INFO(name << ": bound " << rel << " of the diagonal (" << E << ")");
            // Absolute bound; the same through max_error_rel against a declared
            // reference extent; and max_error_rel alone, relative to the first frame's
            // diagonal (stm.h).
            const double first = rel * first_frame_diagonal(a);
            for (int way = 0; way < 3; way++) {
                Params p = {{STM_PARAM_CODEC, 3}, {STM_PARAM_MODE, 2}};
                if (way == 0)
                    p.push_back({STM_PARAM_MAX_ERROR, E});
                else
                    p.push_back({STM_PARAM_MAX_ERROR_REL, rel});
                if (way == 1)
                    p.push_back({STM_PARAM_REFERENCE_EXTENT, diag});
                auto bytes = stmtest::encode(a, p);
                auto back = stmtest::decode_all(bytes);
                const double m = max_abs_error(a, back);
                INFO("way " << way << ": max error " << m << ", " << bytes.size() << " bytes");
                REQUIRE(m <= (way == 2 ? first : E));
                // Not far below either: the bound is used, not a tighter one.
                REQUIRE(m > 0.5 * (way == 2 ? first : E));
            }
        }
    }
}

TEST_CASE("the experimental knobs change what they say", "[traj]")
{
    const Animation a = stmtest::load_dataset("samba", 40);
    auto info = [](const std::vector<uint8_t> &bytes, uint32_t *groups, uint32_t *k0) {
        stm_decoder *dec;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        REQUIRE(stm_decoder_segment_info(dec, 0, nullptr, nullptr, nullptr, nullptr, nullptr,
                                         groups) == STM_OK);
        REQUIRE(stm_decoder_segment_group(dec, 0, 0, nullptr, k0) == STM_OK);
        stm_decoder_free(dec);
    };
    const Params base = {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY}, {STM_PARAM_MODE, STM_MODE_LONG}};
    Params one = base, keep = base;
    one.push_back({STM_PARAM_EXPERIMENTAL_MAX_GROUPS, 1});
    keep = one;
    keep.push_back({STM_PARAM_EXPERIMENTAL_KEEP_FACTOR, 400});
    uint32_t G_default, G_one, G_keep, k_default, k1, k2;
    info(stmtest::encode(a, base), &G_default, &k_default);
    info(stmtest::encode(a, one), &G_one, &k1);
    info(stmtest::encode(a, keep), &G_keep, &k2);
    REQUIRE(G_default > 1); // samba is grouped at the default
    REQUIRE(G_one == 1);
    REQUIRE(G_keep == 1);
    // A larger keep factor keeps fewer components of the one group.
    REQUIRE(k2 < k1);
}

TEST_CASE("the basis step factor is 3 under STED targets and 1 under KG and the bound",
          "[traj]")
{
    // traj_encode.h: STED targets and the visual default quantize the bases and means
    // 3 times coarser than the coefficients' tied step; KG targets, a fixed step and
    // the error bound keep 1.  The default (0) must be the same file as the factor
    // said outright, the other factor a different file, and each target met.
    const Animation a = stmtest::load_dataset("samba", 40);
    const Params base = {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY},
                         {STM_PARAM_MODE, STM_MODE_LONG},
                         {STM_PARAM_EXPERIMENTAL_MAX_GROUPS, 1}};
    struct Case {
        const char *what;
        Params params;
        double factor;
    };
    const Case cases[] = {
        {"STED 0.01", {{STM_PARAM_TARGET_STED, 0.01}}, 3},
        {"the visual default", {}, 3},
        {"KG 0.5 %", {{STM_PARAM_TARGET_KG, 0.5}}, 1},
        {"a fixed step", {{STM_PARAM_STEP, 0.01}}, 1},
        {"the error bound", {{STM_PARAM_MAX_ERROR_REL, 1e-3}}, 1},
    };
    for (const Case &c : cases) {
        INFO(c.what);
        Params p = base;
        p.insert(p.end(), c.params.begin(), c.params.end());
        Params said = p, other = p;
        said.push_back({STM_PARAM_EXPERIMENTAL_BASIS_STEP_FACTOR, c.factor});
        other.push_back({STM_PARAM_EXPERIMENTAL_BASIS_STEP_FACTOR, c.factor == 3 ? 1 : 3});
        const auto def = stmtest::encode(a, p);
        const auto with = stmtest::encode(a, said);
        const auto without = stmtest::encode(a, other);
        // The records differ (the file says which parameters were set): compare the
        // decoded frames, which are the bases' and coefficients' steps at work.
        const auto fd = stmtest::decode_all(def), fw = stmtest::decode_all(with),
                   fo = stmtest::decode_all(without);
        REQUIRE(fd == fw);
        REQUIRE(fd != fo);
        // Each target met at the codec's factor.
        if (c.factor == 3)
            CHECK(sted(a, fd) <= 0.01 * (1 + 1e-6));
        if (std::string(c.what) == "KG 0.5 %")
            CHECK(stmtest::kg_error(a, fd) <= 0.5 * (1 + 1e-4));
        if (std::string(c.what) == "the error bound")
            CHECK(max_abs_error(a, fd) <= 1e-3 * first_frame_diagonal(a)); // no extent declared
    }
}

TEST_CASE("the error bound holds in several segments, groups and the adaptive mode", "[traj]")
{
    const Animation a = stmtest::load_dataset("samba", 60);
    const double E = 2e-3 * diagonal(a);
    for (int mode : {0, 1, 2}) {
        INFO("mode " << mode);
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3},
                                         {STM_PARAM_MODE, (double)mode},
                                         {STM_PARAM_BLOCK_FRAMES, 25},
                                         {STM_PARAM_GAMMA_MAX, 20},
                                         {STM_PARAM_MAX_ERROR, E}});
        auto back = stmtest::decode_all(bytes);
        REQUIRE(max_abs_error(a, back) <= E);
    }
}

TEST_CASE("codec 3 meets a STED target", "[traj]")
{
    const Animation a = stmtest::load_dataset("robot-dance");
    for (double target : {0.05, 0.01}) {
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_TARGET_STED, target}});
        auto back = stmtest::decode_all(bytes);
        const double s = sted(a, back);
        INFO("target " << target << ": STED " << s << ", " << bytes.size() << " bytes");
        // One segment: the segment's STED is the sequence's.
        REQUIRE(s <= target * (1 + 1e-9));
        REQUIRE(s >= 0.8 * target);
    }
}

TEST_CASE("a fixed step gives a smaller error for a finer step", "[traj]")
{
    const Animation a = stmtest::load_dataset("bone", 100);
    double last = HUGE_VAL;
    for (double step : {0.1, 0.01, 0.001}) {
        auto back = stmtest::decode_all(
            stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_STEP, step}}));
        const double kg = stmtest::kg_error(a, back);
        INFO("step " << step << ": KG " << kg);
        REQUIRE(kg < last);
        last = kg;
    }
}

TEST_CASE("codec 3 frames read alone equal frames read in a batch", "[traj]")
{
    const Animation a = stmtest::load_dataset("samba", 80);
    for (double bound : {0.0, 0.002}) {
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3},
                                         {STM_PARAM_MODE, 2},
                                         {STM_PARAM_LONG_BLOCK_FRAMES, 30},
                                         {STM_PARAM_MAX_ERROR, bound}});
        const auto all = stmtest::decode_all(bytes);
        stm_decoder *dec;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        REQUIRE(stm_decoder_num_segments(dec) == 3);
        std::vector<uint64_t> order(a.num_frames);
        for (uint64_t f = 0; f < a.num_frames; f++)
            order[f] = f;
        std::shuffle(order.begin(), order.end(), std::mt19937(7));
        std::vector<float> one(3 * (size_t)a.num_vertices);
        for (uint64_t f : order) {
            REQUIRE(stm_decoder_read_frame(dec, f, one.data()) == STM_OK);
            REQUIRE(std::equal(one.begin(), one.end(),
                               all.begin() + (ptrdiff_t)(f * one.size())));
        }
        stm_decoder_free(dec);
    }
}

TEST_CASE("the decoder's thread count changes no bit of any frame", "[traj][threads]")
{
    // Several segments and groups (the groups decode in parallel), with and without
    // the error-bounded mode's corrections (applied after the parallel reconstruction),
    // read whole, in batches crossing segments and frame by frame.
    const Animation a = stmtest::load_dataset("samba", 80);
    for (double bound : {0.0, 0.002}) {
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3},
                                         {STM_PARAM_MODE, 2},
                                         {STM_PARAM_LONG_BLOCK_FRAMES, 30},
                                         {STM_PARAM_TARGET_KG, 0.5},
                                         {STM_PARAM_MAX_ERROR, bound}});
        const auto serial = stmtest::decode_all(bytes);
        for (uint32_t threads : {2u, 3u, 8u}) {
            stm_decoder *dec;
            REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
            REQUIRE(stm_decoder_set_threads(dec, threads) == STM_OK);
            REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
            uint32_t groups = 0;
            REQUIRE(stm_decoder_segment_info(dec, 1, nullptr, nullptr, nullptr, nullptr,
                                             nullptr, &groups) == STM_OK);
            REQUIRE(groups > 1);
            std::vector<float> all(serial.size());
            REQUIRE(stm_decoder_read_frames(dec, 0, a.num_frames, all.data()) == STM_OK);
            REQUIRE(all == serial);
            const size_t fv = 3 * (size_t)a.num_vertices;
            std::vector<float> batch(7 * fv);
            for (uint64_t f = 0; f + 7 <= a.num_frames; f += 11) {
                REQUIRE(stm_decoder_read_frames(dec, f, 7, batch.data()) == STM_OK);
                REQUIRE(std::equal(batch.begin(), batch.end(),
                                   serial.begin() + (ptrdiff_t)(f * fv)));
            }
            stm_decoder_free(dec);
        }
    }
}

TEST_CASE("one large frame shared between threads is the frame of one thread",
          "[traj][threads]")
{
    // 40000 vertices: a single-frame read on several threads splits the frame into
    // slices of vertices (traj_codec.c), with the corrections applied after.
    const Animation a = stmtest::make_wave(200, 200, 12);
    for (double bound : {0.0, 1e-4}) {
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3},
                                         {STM_PARAM_TARGET_KG, 0.5},
                                         {STM_PARAM_MAX_ERROR, bound}});
        const auto serial = stmtest::decode_all(bytes);
        const size_t fv = 3 * (size_t)a.num_vertices;
        stm_decoder *dec;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_set_threads(dec, 3) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        std::vector<float> one(fv);
        for (uint64_t f : {5u, 0u, 11u, 6u}) {
            REQUIRE(stm_decoder_read_frame(dec, f, one.data()) == STM_OK);
            REQUIRE(std::equal(one.begin(), one.end(), serial.begin() + (ptrdiff_t)(f * fv)));
        }
        stm_decoder_free(dec);
    }
}

TEST_CASE("a vertex subset decodes only its groups, its vertices bit for bit",
          "[traj][subset]")
{
    const Animation a = stmtest::load_dataset("samba", 60);
    const size_t fv = 3 * (size_t)a.num_vertices;
    for (double bound : {0.0, 0.002}) {
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3},
                                         {STM_PARAM_MODE, 2},
                                         {STM_PARAM_LONG_BLOCK_FRAMES, 30},
                                         {STM_PARAM_TARGET_KG, 0.5},
                                         {STM_PARAM_MAX_ERROR, bound}});
        const auto serial = stmtest::decode_all(bytes);
        for (uint32_t threads : {1u, 2u}) {
            stm_decoder *dec;
            REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
            REQUIRE(stm_decoder_set_vertex_subset(dec, 0, nullptr) == STM_ERROR_BAD_STATE);
            REQUIRE(stm_decoder_set_threads(dec, threads) == STM_OK);
            REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
            REQUIRE(stm_decoder_num_segments(dec) == 2);
            // A piece: the vertices of segment 0's group 0 and a few of group 2.
            std::vector<uint32_t> labels(a.num_vertices), ids;
            uint32_t groups = 0;
            REQUIRE(stm_decoder_segment_labels(dec, 0, labels.data()) == STM_OK);
            REQUIRE(stm_decoder_segment_info(dec, 0, nullptr, nullptr, nullptr, nullptr,
                                             nullptr, &groups) == STM_OK);
            REQUIRE(groups >= 4);
            for (uint32_t v = 0; v < a.num_vertices; v++)
                if (labels[v] == 0 || (labels[v] == 2 && v % 50 == 0))
                    ids.push_back(v);
            std::reverse(ids.begin(), ids.end());
            ids.push_back(ids[0]); // repeats are allowed
            // Refusals change nothing.
            uint32_t beyond = a.num_vertices;
            REQUIRE(stm_decoder_set_vertex_subset(dec, 1, &beyond) == STM_ERROR_INVALID_ARGUMENT);
            REQUIRE(stm_decoder_set_vertex_subset(dec, 3, nullptr) == STM_ERROR_INVALID_ARGUMENT);
            REQUIRE(stm_decoder_set_vertex_subset(dec, ids.size(), ids.data()) == STM_OK);
            std::vector<float> frames(serial.size(), -1.f);
            REQUIRE(stm_decoder_read_frames(dec, 0, a.num_frames, frames.data()) == STM_OK);
            for (uint64_t f = 0; f < a.num_frames; f++)
                for (uint32_t v : ids)
                    for (int ax = 0; ax < 3; ax++)
                        REQUIRE(frames[f * fv + 3 * v + ax] == serial[f * fv + 3 * v + ax]);
            uint64_t decoded = 0, skipped = 0;
            REQUIRE(stm_decoder_group_counts(dec, &decoded, &skipped) == STM_OK);
            CHECK(skipped > 0);
            CHECK(decoded + skipped >= groups);
            CHECK(decoded < skipped); // 2 of at least 4 groups in segment 0
            // One frame at a time, and float64 out, the same.
            std::vector<double> f64(fv);
            REQUIRE(stm_decoder_read_frames_f64(dec, 41, 1, f64.data()) == STM_OK);
            for (uint32_t v : ids)
                REQUIRE((float)f64[3 * v] == serial[41 * fv + 3 * v]);
            // count 0: every vertex again, the whole frames.
            REQUIRE(stm_decoder_set_vertex_subset(dec, 0, nullptr) == STM_OK);
            REQUIRE(stm_decoder_read_frames(dec, 0, a.num_frames, frames.data()) == STM_OK);
            REQUIRE(frames == serial);
            stm_decoder_free(dec);
        }
    }
}

TEST_CASE("a damaged group fails alike on one thread and on several", "[traj][threads]")
{
    const Animation a = stmtest::load_dataset("samba", 30);
    auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_TARGET_KG, 0.5}});
    // Flip bytes inside the segment's payload (the chunk CRC is fixed afterwards by
    // nothing: the decoder must see the damage as a CRC failure or as corrupt data in
    // both cases, never a crash, and report the same status).
    stm_decoder *probe;
    REQUIRE(stm_decoder_create(&probe, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(probe, bytes.data(), bytes.size()) == STM_OK);
    const uint64_t conn = stm_decoder_connectivity_bytes(probe);
    stm_decoder_free(probe);
    for (size_t at : {conn + 200, conn + 2000, bytes.size() / 2, bytes.size() - 300}) {
        auto bad = bytes;
        bad[at] ^= 0x5A;
        stm_status got[2];
        for (int t = 0; t < 2; t++) {
            stm_decoder *dec;
            REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
            REQUIRE(stm_decoder_set_threads(dec, t ? 2 : 1) == STM_OK);
            std::vector<float> out(3 * (size_t)a.num_vertices * a.num_frames);
            got[t] = stm_decoder_open_memory(dec, bad.data(), bad.size());
            if (got[t] == STM_OK)
                got[t] = stm_decoder_read_frames(dec, 0, a.num_frames, out.data());
            stm_decoder_free(dec);
        }
        REQUIRE(got[0] == got[1]);
    }
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_set_threads(dec, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_decoder_set_threads(nullptr, 2) == STM_ERROR_INVALID_ARGUMENT);
    stm_decoder_free(dec);
}

TEST_CASE("the reconstruction is the stated sum, bit for bit, at every group size",
          "[traj][reconstruct]")
{
    // traj.h: mean + c_0 w_0 + c_1 w_1 + ... in increasing j, each product rounded to
    // float32 before its addition.  Sizes cover the vector blocks (16 and 8 lanes) and
    // every tail; values of mixed magnitudes make any reordering visible.
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    for (uint32_t nv : {1u, 7u, 8u, 9u, 15u, 16u, 17u, 23u, 24u, 25u, 100u, 1031u}) {
        for (uint32_t k : {0u, 1u, 5u, 33u}) {
            if (k > nv)
                continue;
            const uint32_t tau = 3;
            stm__traj_group g;
            REQUIRE(stm__traj_group_alloc(&mem, &g, nv, tau, k) == STM_OK);
            for (uint32_t i = 0; i < 3 * tau; i++)
                g.mean[i] = u(rng) * 100.f;
            for (uint32_t i = 0; i < 3 * tau * k; i++)
                g.basis[i] = u(rng) * (i % 3 ? 1e-3f : 1.f);
            for (uint32_t i = 0; i < k * nv; i++)
                g.coeff[i] = u(rng) * (i % 5 ? 10.f : 1e4f);
            std::vector<uint32_t> verts(nv);
            for (uint32_t v = 0; v < nv; v++)
                verts[v] = 2 * (nv - 1 - v) + 1; // scattered, reversed
            std::vector<float> plain(3 * (size_t)nv), scattered(6 * (size_t)nv, -7.f);
            for (uint32_t t = 0; t < tau; t++) {
                stm__traj_reconstruct(&g, t, nullptr, plain.data());
                stm__traj_reconstruct(&g, t, verts.data(), scattered.data());
                for (uint32_t v = 0; v < nv; v++)
                    for (uint32_t ax = 0; ax < 3; ax++) {
                        volatile float sum = g.mean[3 * t + ax];
                        for (uint32_t j = 0; j < k; j++) {
                            volatile float prod =
                                g.coeff[(size_t)j * nv + v] * g.basis[(size_t)(3 * t + ax) * k + j];
                            sum = sum + prod;
                        }
                        REQUIRE(plain[3 * (size_t)v + ax] == sum);
                        REQUIRE(scattered[3 * (size_t)verts[v] + ax] == sum);
                        REQUIRE(scattered[3 * (size_t)(verts[v] - 1) + ax] == -7.f);
                    }
            }
            stm__traj_group_free(&mem, &g);
        }
    }
}

TEST_CASE("int8 and int16 coefficient columns reconstruct the bits of their floats",
          "[traj][reconstruct]")
{
    // traj.h: a column held as integers q is (float)q * step where it is read, the
    // float the decoder would otherwise store.  Every block size and tail (16, 8,
    // scalar), columns of all three widths mixed, extreme integers of each width.
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    const float step = 0.0123f;
    for (uint32_t nv : {1u, 7u, 8u, 9u, 16u, 17u, 25u, 33u, 1031u}) {
        for (uint32_t k : {1u, 3u, 7u}) {
            const uint32_t tau = 2;
            std::vector<uint8_t> width(k);
            for (uint32_t j = 0; j < k; j++)
                width[j] = uint8_t(j % 3 == 0 ? 1 : j % 3 == 1 ? 2 : 4);
            stm__traj_group f, c;
            REQUIRE(stm__traj_group_alloc(&mem, &f, nv, tau, k) == STM_OK);
            REQUIRE(stm__traj_group_alloc_cols(&mem, &c, nv, tau, k, width.data(), step) == STM_OK);
            for (uint32_t i = 0; i < 3 * tau; i++)
                f.mean[i] = c.mean[i] = u(rng) * 100.f;
            for (uint32_t i = 0; i < 3 * tau * k; i++)
                f.basis[i] = c.basis[i] = u(rng);
            for (uint32_t j = 0; j < k; j++) {
                const int32_t lim = width[j] == 1 ? 127 : width[j] == 2 ? 32767 : 5000000;
                unsigned char *col = c.col_data + c.col_offset[j];
                for (uint32_t v = 0; v < nv; v++) {
                    int32_t q = v % 4 == 0   ? lim
                                : v % 4 == 1 ? -lim - (width[j] < 4)
                                             : int32_t(u(rng) * float(lim));
                    const float val = float(q) * step;
                    f.coeff[(size_t)j * nv + v] = val;
                    if (width[j] == 1) {
                        const int8_t b = int8_t(q);
                        memcpy(col + v, &b, 1);
                    } else if (width[j] == 2) {
                        const int16_t b = int16_t(q);
                        memcpy(col + 2 * (size_t)v, &b, 2);
                    } else {
                        memcpy(col + 4 * (size_t)v, &val, 4);
                    }
                }
            }
            std::vector<float> a(3 * (size_t)nv), b(3 * (size_t)nv);
            for (uint32_t t = 0; t < tau; t++) {
                stm__traj_reconstruct(&f, t, nullptr, a.data());
                stm__traj_reconstruct(&c, t, nullptr, b.data());
                REQUIRE(memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
                // A range starting mid-block, as a thread's slice does.
                std::fill(b.begin(), b.end(), 0.f);
                stm__traj_reconstruct_range(&c, t, nv / 3, nv, nullptr, b.data());
                REQUIRE(memcmp(a.data() + 3 * (size_t)(nv / 3), b.data() + 3 * (size_t)(nv / 3),
                               3 * (size_t)(nv - nv / 3) * sizeof(float)) == 0);
            }
            stm__traj_group_free(&mem, &f);
            stm__traj_group_free(&mem, &c);
        }
    }
}

TEST_CASE("the decoder keeps each coefficient column of a large group in the narrowest form", "[traj][reconstruct]")
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__traj_codes codes;
    // Large enough for the compact form (STM__TRAJ_COMPACT_BYTES); the first five
    // vertices hold the extremes, the others 0.
    const uint32_t nv = 30000, tau = 2, k = 3;
    static_assert(size_t(nv) * k * sizeof(float) >= STM__TRAJ_COMPACT_BYTES, "compact");
    REQUIRE(stm__traj_codes_alloc(&mem, &codes, nv, tau, k) == STM_OK);
    codes.step = 0.5f;
    codes.mean_step = 1.f;
    for (uint32_t j = 0; j < k; j++)
        codes.basis_step[j] = 1.f;
    for (uint32_t i = 0; i < 3 * tau; i++)
        codes.mean_q[i] = 0;
    for (uint32_t i = 0; i < 3 * tau * k; i++)
        codes.basis_q[i] = 1;
    const int32_t cols[3][5] = {{-128, 127, 0, 1, -1}, {-129, 5, 0, 0, 0}, {40000, 0, 0, 0, -2}};
    for (uint32_t j = 0; j < k; j++)
        for (uint32_t v = 0; v < nv; v++)
            codes.coeff_q[j * nv + v] = v < 5 ? cols[j][v] : 0;
    stm__traj_group g;
    REQUIRE(stm__traj_codes_dequantize(&mem, &codes, &g) == STM_OK);
    REQUIRE(g.col_width != nullptr);
    CHECK(g.col_width[0] == 1);
    CHECK(g.col_width[1] == 2);
    CHECK(g.col_width[2] == 4);
    std::vector<float> xyz(3 * nv);
    stm__traj_reconstruct(&g, 0, nullptr, xyz.data());
    for (uint32_t v = 0; v < 5; v++) {
        float sum = 0.f;
        for (uint32_t j = 0; j < k; j++)
            sum = sum + float(cols[j][v]) * 0.5f * 1.f;
        CHECK(xyz[3 * v] == sum);
    }
    stm__traj_group_free(&mem, &g);
    // A small group keeps floats (in cache, the conversion would cost).
    stm__traj_codes small;
    REQUIRE(stm__traj_codes_alloc(&mem, &small, 5, tau, k) == STM_OK);
    small.step = 0.5f;
    small.mean_step = 1.f;
    for (uint32_t j = 0; j < k; j++)
        small.basis_step[j] = 1.f;
    std::fill(small.mean_q, small.mean_q + 3 * tau, 0);
    std::fill(small.basis_q, small.basis_q + 3 * tau * k, 1);
    std::fill(small.coeff_q, small.coeff_q + 5 * k, 3);
    REQUIRE(stm__traj_codes_dequantize(&mem, &small, &g) == STM_OK);
    REQUIRE(g.col_width != nullptr);
    CHECK(g.col_width[0] == 4);
    stm__traj_group_free(&mem, &g);
    stm__traj_codes_free(&mem, &small);
    stm__traj_codes_free(&mem, &codes);
}

TEST_CASE("threads and batch sizes do not change a codec 3 file", "[traj]")
{
    const Animation a = stmtest::load_dataset("samba", 40);
    const Params p = {{STM_PARAM_CODEC, 3}, {STM_PARAM_MODE, 2}, {STM_PARAM_TARGET_KG, 0.3}};
    auto one = stmtest::encode(a, p, 40);
    Params p2 = p;
    p2.push_back({STM_PARAM_THREADS, 2});
    REQUIRE(stmtest::encode(a, p2, 3) == one);
    // Several groups were tried and, on samba, chosen.
    stm_decoder *dec;
    uint32_t groups = 0;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, one.data(), one.size()) == STM_OK);
    REQUIRE(stm_decoder_segment_info(dec, 0, nullptr, nullptr, nullptr, nullptr, nullptr,
                                     &groups) == STM_OK);
    REQUIRE(groups > 1);
    stm_decoder_free(dec);
}

TEST_CASE("codec 3 handles degenerate animations", "[traj]")
{
    SECTION("static frames")
    {
        Animation a = stmtest::make_wave(6, 5, 1);
        for (int f = 1; f < 10; f++)
            a.xyz.insert(a.xyz.end(), a.xyz.begin(), a.xyz.begin() + 3 * a.num_vertices);
        a.num_frames = 10;
        auto back = stmtest::decode_all(stmtest::encode(a, {{STM_PARAM_CODEC, 3}}));
        REQUIRE(stmtest::kg_error(a, back) <= 0.5 * (1 + 1e-4));
    }
    SECTION("every vertex at the origin, and a point cloud without cells")
    {
        Animation a;
        a.num_vertices = 5;
        a.num_frames = 4;
        a.xyz.assign(3 * 5 * 4, 0.0f);
        auto back = stmtest::decode_all(stmtest::encode(a, {{STM_PARAM_CODEC, 3}}));
        REQUIRE(back == a.xyz);
        for (size_t i = 0; i < a.xyz.size(); i++)
            a.xyz[i] = (float)(i % 7) * 0.25f - 1.0f;
        back = stmtest::decode_all(
            stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_MAX_ERROR, 1e-3}}));
        REQUIRE(max_abs_error(a, back) <= 1e-3);
    }
    SECTION("a bound below float32 resolution is refused")
    {
        Animation a = stmtest::make_wave(4, 4, 5);
        for (float &x : a.xyz)
            x += 1000.0f;
        stm_encoder *enc;
        std::vector<uint8_t> out;
        REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
        REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MAX_ERROR, 1e-9) == STM_OK);
        REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(),
                                     a.cell_types.data(), a.cell_offsets.data(),
                                     a.connectivity.data()) == STM_OK);
        REQUIRE(stm_encoder_open_callback(enc, stmtest::append_bytes, &out) == STM_OK);
        // Refused at the first frame (issue 14), with the finest bound achievable.
        REQUIRE(stm_encoder_push_frames(enc, a.xyz.data(), a.num_frames, nullptr) ==
                STM_ERROR_INVALID_ARGUMENT);
        REQUIRE(std::string(stm_encoder_error_detail(enc)).find("float32") != std::string::npos);
        REQUIRE(std::string(stm_encoder_error_detail(enc)).find("finest") != std::string::npos);
        stm_encoder_free(enc);
    }
}

TEST_CASE("the decoder's integers equal the encoder's", "[traj][predict]")
{
    // White box: codes written by the encoder's writer and parsed by the decoder's
    // reader, over the traversal of a real mesh, with large and small values.
    const Animation a = stmtest::load_dataset("robot-dance", 2);
    stm_allocator none{};
    (void)none;
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__cells cells;
    REQUIRE(stm__cells_copy(&mem, &cells, a.num_vertices, a.cell_types.size(),
                            a.cell_types.data(), a.cell_offsets.data(), a.connectivity.data(),
                            nullptr) == STM_OK);
    stm__graph graph;
    REQUIRE(stm__graph_build(&mem, &graph, a.num_vertices, cells.num_cells, cells.types,
                             cells.offsets, cells.points) == STM_OK);
    stm__tri_mesh tri;
    REQUIRE(stm__tri_mesh_build(&mem, &cells, a.num_vertices, &tri) == STM_OK);
    // A group: every third vertex plus a block (its borders cut triangles).
    std::vector<uint32_t> verts;
    for (uint32_t v = 0; v < a.num_vertices; v++)
        if (v % 3 == 0 || v < a.num_vertices / 2)
            verts.push_back(v);
    stm__traversal trav;
    REQUIRE(stm__traversal_build(&mem, &graph, &tri, verts.data(), (uint32_t)verts.size(),
                                 &trav) == STM_OK);
    // Every position is visited once; parallelograms exist on this mesh.
    std::vector<uint32_t> seen(verts.size(), 0);
    for (uint32_t i = 0; i < trav.n; i++)
        seen[trav.order[i]]++;
    REQUIRE(std::all_of(seen.begin(), seen.end(), [](uint32_t c) { return c == 1; }));
    REQUIRE(trav.pg_start[trav.n] > trav.n / 2);

    const uint32_t nv = (uint32_t)verts.size(), tau = 7, k = 5;
    stm__traj_codes codes;
    REQUIRE(stm__traj_codes_alloc(&mem, &codes, nv, tau, k) == STM_OK);
    std::mt19937 rng(3);
    std::uniform_int_distribution<int32_t> small(-40, 40);
    std::uniform_int_distribution<int32_t> big(-STM__TRAJ_QMAX / 8, STM__TRAJ_QMAX / 8);
    codes.step = 0.01f;
    codes.mean_step = 0.001f;
    for (uint32_t j = 0; j < k; j++)
        codes.basis_step[j] = 0.1f / (float)(j + 1);
    for (size_t i = 0; i < 3 * (size_t)tau; i++)
        codes.mean_q[i] = big(rng);
    for (size_t i = 0; i < 3 * (size_t)tau * k; i++)
        codes.basis_q[i] = small(rng);
    for (uint32_t j = 0; j < k; j++)
        for (uint32_t v = 0; v < nv; v++) // smooth columns, one extreme, one random
            codes.coeff_q[(size_t)j * nv + v] =
                j == 0 ? (int32_t)(verts[v] % 97) - 48
                : j == 1 ? (v % 2 ? STM__TRAJ_QMAX / 4 : -STM__TRAJ_QMAX / 4)
                         : small(rng);
    char detail[STM__DETAIL_SIZE] = "";
    size_t sizes[2] = {0, 0};
    for (unsigned model = 0; model < 2; model++) {
        INFO("model " << model);
        stm__buf out;
        stm__buf_init(&out, &mem);
        REQUIRE(stm__traj_write_group(&mem, &codes, &trav, model, 0, &out, detail) == STM_OK);
        sizes[model] = out.size;
        stm__cursor c{out.data, out.size, 0};
        stm__traj_codes back;
        REQUIRE(stm__traj_read_group(&mem, &c, nv, tau, k, &trav, 8, &back, detail) == STM_OK);
        REQUIRE(c.left == 0);
        REQUIRE(std::equal(codes.mean_q, codes.mean_q + 3 * tau, back.mean_q));
        REQUIRE(std::equal(codes.basis_q, codes.basis_q + 3 * tau * k, back.basis_q));
        REQUIRE(std::equal(codes.coeff_q, codes.coeff_q + (size_t)k * nv, back.coeff_q));
        REQUIRE(back.step == codes.step);
        REQUIRE(back.mean_step == codes.mean_step);
        stm__traj_codes_free(&mem, &back);
        // Every cut of the stream is refused, never read past.
        for (size_t cut = 0; cut < out.size; cut += 1 + out.size / 200) {
            stm__cursor cc{out.data, cut, 0};
            stm__traj_codes junk;
            REQUIRE(stm__traj_read_group(&mem, &cc, nv, tau, k, &trav, 8, &junk, detail) ==
                    STM_ERROR_CORRUPT);
        }
        // The model byte (the fourth mean order, after k, step and mean step): model 1
        // is refused in a 1.7 file, an unknown model in any.
        const size_t model_at = 4 + 4 + 4 + 3;
        REQUIRE(out.data[model_at] == model);
        {
            stm__cursor cc{out.data, out.size, 0};
            stm__traj_codes junk;
            REQUIRE(stm__traj_read_group(&mem, &cc, nv, tau, k, &trav, 7, &junk, detail) ==
                    (model == 0 ? STM_OK : STM_ERROR_CORRUPT));
            if (model == 0)
                stm__traj_codes_free(&mem, &junk);
            else
                REQUIRE(std::string(detail).find("model 1") != std::string::npos);
        }
        out.data[model_at] = 2;
        {
            stm__cursor cc{out.data, out.size, 0};
            stm__traj_codes junk;
            REQUIRE(stm__traj_read_group(&mem, &cc, nv, tau, k, &trav, 8, &junk, detail) ==
                    STM_ERROR_CORRUPT);
        }
        stm__buf_free(&out);
    }
    // Random residuals are model 1's worst case: its counted contexts must still not
    // lose more than a few bytes to model 0's on them.
    INFO("model 0 " << sizes[0] << " B, model 1 " << sizes[1] << " B");
    REQUIRE(sizes[1] <= sizes[0] + sizes[0] / 50);
    stm__traj_codes_free(&mem, &codes);
    stm__traversal_free(&mem, &trav);
    stm__tri_mesh_free(&mem, &tri);
    stm__graph_free(&mem, &graph);
    stm__cells_free(&mem, &cells);
}

namespace {

// The parallelogram rule as docs/format.md states it, by listing every parallelogram
// (quadratic; for small meshes): the reference the per-edge sums must equal.
int64_t reference_predict(const stm__traversal &t, const stm__tri_mesh &tri,
                          const std::vector<uint32_t> &verts, const std::vector<uint32_t> &pos,
                          const int32_t *vals, uint32_t i)
{
    const uint32_t NONE = UINT32_MAX, gv = verts[t.order[i]];
    auto rdiv = [](int64_t s, int64_t n) { return s >= 0 ? (s + n / 2) / n : -((-s + n / 2) / n); };
    auto earlier = [&](uint32_t v) { return pos[v] != NONE && pos[v] < i; };
    int64_t sum = 0, count = 0;
    for (size_t x = 0; x < tri.num_tris; x++) {
        const uint32_t *tv = tri.tris + 3 * x;
        if (tv[0] != gv && tv[1] != gv && tv[2] != gv)
            continue;
        uint32_t ab[2], m = 0;
        for (int c = 0; c < 3; c++)
            if (tv[c] != gv)
                ab[m++] = tv[c];
        if (!earlier(ab[0]) || !earlier(ab[1]))
            continue;
        for (size_t y = 0; y < tri.num_tris; y++) {
            const uint32_t *ov = tri.tris + 3 * y;
            if (y == x)
                continue;
            bool has_a = false, has_b = false;
            uint32_t d = NONE;
            for (int c = 0; c < 3; c++) {
                if (ov[c] == ab[0])
                    has_a = true;
                else if (ov[c] == ab[1])
                    has_b = true;
                else
                    d = ov[c];
            }
            if (!has_a || !has_b || d == NONE || d == gv || !earlier(d))
                continue;
            sum += (int64_t)vals[pos[ab[0]]] + vals[pos[ab[1]]] - vals[pos[d]];
            count++;
        }
    }
    if (count)
        return rdiv(sum, count);
    int64_t nsum = 0, n = 0;
    for (size_t e = t.nb_start[i]; e < t.nb_start[i + 1]; e++, n++)
        nsum += vals[t.nb[e]];
    return n ? rdiv(nsum, n) : 0;
}

// Every position's prediction, computed as the codec does (running per-edge sums),
// against the reference, for several columns of values.
void check_against_reference(const std::vector<uint8_t> &types, const std::vector<uint32_t> &offsets,
                             const std::vector<uint32_t> &points, uint32_t V,
                             const std::vector<uint32_t> &verts)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__cells cells;
    REQUIRE(stm__cells_copy(&mem, &cells, V, types.size(), types.data(), offsets.data(),
                            points.data(), nullptr) == STM_OK);
    stm__graph graph;
    REQUIRE(stm__graph_build(&mem, &graph, V, cells.num_cells, cells.types, cells.offsets,
                             cells.points) == STM_OK);
    stm__tri_mesh tri;
    REQUIRE(stm__tri_mesh_build(&mem, &cells, V, &tri) == STM_OK);
    stm__traversal trav;
    REQUIRE(stm__traversal_build(&mem, &graph, &tri, verts.data(), (uint32_t)verts.size(),
                                 &trav) == STM_OK);
    std::vector<uint32_t> pos(V, UINT32_MAX);
    for (uint32_t i = 0; i < trav.n; i++)
        pos[verts[trav.order[i]]] = i;
    stm__pg_state pg;
    REQUIRE(stm__pg_state_alloc(&mem, &trav, &pg) == STM_OK);
    std::mt19937 rng(11);
    size_t with_parallelograms = 0;
    for (int column = 0; column < 4; column++) {
        std::uniform_int_distribution<int32_t> dist(column < 2 ? -1000 : -STM__TRAJ_QMAX / 4,
                                                    column < 2 ? 1000 : STM__TRAJ_QMAX / 4);
        std::vector<int32_t> vals(trav.n);
        for (auto &v : vals)
            v = dist(rng);
        stm__pg_state_reset(&pg);
        for (uint32_t i = 0; i < trav.n; i++) {
            INFO("column " << column << ", position " << i);
            const int64_t want = reference_predict(trav, tri, verts, pos, vals.data(), i);
            REQUIRE(stm__predict(&trav, STM__PRED_PARALLELOGRAM, vals.data(), i, &pg) == want);
            if (trav.pg_start[i + 1] > trav.pg_start[i])
                with_parallelograms++;
            stm__predict_decoded(&trav, vals.data(), i, &pg);
        }
    }
    REQUIRE(with_parallelograms > 0); // the meshes do exercise the rule
    stm__pg_state_free(&mem, &pg);
    stm__traversal_free(&mem, &trav);
    stm__tri_mesh_free(&mem, &tri);
    stm__graph_free(&mem, &graph);
    stm__cells_free(&mem, &cells);
}

void add_cell(std::vector<uint8_t> &types, std::vector<uint32_t> &offsets,
              std::vector<uint32_t> &points, std::initializer_list<uint32_t> ids)
{
    types.push_back(ids.size() == 3 ? STM_CELL_TRIANGLE : STM_CELL_POLYGON);
    points.insert(points.end(), ids);
    offsets.push_back((uint32_t)points.size());
}

} // namespace

TEST_CASE("the per-edge parallelogram sums predict what the listed parallelograms do",
          "[traj][predict]")
{
    SECTION("a real mesh, a group with cut triangles")
    {
        const Animation a = stmtest::load_dataset("robot-dance", 1);
        std::vector<uint32_t> verts;
        for (uint32_t v = 0; v < a.num_vertices && verts.size() < 900; v++)
            if (v % 3 == 0 || v < a.num_vertices / 2)
                verts.push_back(v);
        check_against_reference(a.cell_types, a.cell_offsets, a.connectivity, a.num_vertices,
                                verts);
    }
    SECTION("a fan, repeated triangles, a polygon, a non-manifold edge")
    {
        std::vector<uint8_t> types;
        std::vector<uint32_t> offsets{0}, points;
        const uint32_t rim = 60;
        for (uint32_t i = 0; i < rim; i++)
            add_cell(types, offsets, points, {0, 1 + i, 1 + (i + 1) % rim});
        for (int r = 0; r < 25; r++) // one triangle 25 times, another in both windings
            add_cell(types, offsets, points, {3, 4, 40});
        for (int r = 0; r < 5; r++) {
            add_cell(types, offsets, points, {5, 6, 41});
            add_cell(types, offsets, points, {6, 5, 42});
        }
        add_cell(types, offsets, points, {61, 62, 63, 64, 65, 66, 67}); // a fan-split polygon
        for (uint32_t d = 43; d < 52; d++) // nine triangles on the edge 7-8
            add_cell(types, offsets, points, {7, 8, d});
        std::vector<uint32_t> all(68), some;
        for (uint32_t v = 0; v < 68; v++) {
            all[v] = v;
            if (v % 4 != 1)
                some.push_back(v);
        }
        check_against_reference(types, offsets, points, 68, all);
        check_against_reference(types, offsets, points, 68, some);
    }
    SECTION("random triangles on few vertices")
    {
        std::vector<uint8_t> types;
        std::vector<uint32_t> offsets{0}, points;
        std::mt19937 rng(5);
        std::uniform_int_distribution<uint32_t> pick(0, 11);
        while (types.size() < 300) {
            uint32_t a = pick(rng), b = pick(rng), c = pick(rng);
            if (a != b && b != c && a != c)
                add_cell(types, offsets, points, {a, b, c});
        }
        std::vector<uint32_t> all(12);
        for (uint32_t v = 0; v < 12; v++)
            all[v] = v;
        check_against_reference(types, offsets, points, 12, all);
    }
}

TEST_CASE("the prediction rounds halves away from zero, the same on both sides", "[predict]")
{
    // Two earlier neighbours 1 and 2: the average 1.5 rounds to 2; -1 and -2 to -2.
    stm__traversal t{};
    uint32_t order[3] = {0, 1, 2};
    size_t nb_start[4] = {0, 0, 1, 3};
    uint32_t nb[3] = {0, 0, 1};
    size_t pg_start[4] = {0, 0, 0, 0};
    t.n = 3;
    t.order = order;
    t.nb_start = nb_start;
    t.nb = nb;
    t.pg_start = pg_start;
    int32_t pos[3] = {1, 2, 0}, neg[3] = {-1, -2, 0};
    REQUIRE(stm__predict(&t, STM__PRED_NEIGHBOURS, pos, 2, nullptr) == 2);
    REQUIRE(stm__predict(&t, STM__PRED_NEIGHBOURS, neg, 2, nullptr) == -2);
    REQUIRE(stm__predict(&t, STM__PRED_PARALLELOGRAM, pos, 2, nullptr) == 2); // falls back
    REQUIRE(stm__predict(&t, STM__PRED_NONE, pos, 2, nullptr) == 0);
    REQUIRE(stm__predict(&t, STM__PRED_NEIGHBOURS, pos, 0, nullptr) == 0);    // no neighbour
}

// ---------------------------------------------------------------------------------
// Vertex groups: k-means of the trajectories (traj_groups.c, stm__traj_kmeans)
// ---------------------------------------------------------------------------------

namespace {

// tau frames of V vertices, [tau][V][3].
struct Trajectories {
    uint32_t V = 0, tau = 0;
    std::vector<float> xyz;
    float *at(uint32_t t, uint32_t v) { return &xyz[(3 * ((size_t)t * V + v))]; }
    stm__frames_view view() const { return {xyz.data(), 3 * (size_t)V, tau, V}; }
};

// K clusters of V vertices, assigned in a shuffled order (truth[v] = cluster of v).
// Cluster c moves along a straight line with its own velocity; every vertex stays
// within 0.01 of its cluster's path.  same_start: every cluster starts at the origin,
// so only the later frames tell the clusters apart; otherwise the starts are 10 apart.
Trajectories clustered(uint32_t V, uint32_t tau, uint32_t K, bool same_start,
                       std::vector<uint32_t> &truth, unsigned seed)
{
    std::mt19937 rng(seed);
    truth.resize(V);
    for (uint32_t v = 0; v < V; v++)
        truth[v] = v % K;
    std::shuffle(truth.begin(), truth.end(), rng);
    std::uniform_real_distribution<float> jitter(-0.005f, 0.005f);
    Trajectories tr;
    tr.V = V;
    tr.tau = tau;
    tr.xyz.resize(3 * (size_t)V * tau);
    std::vector<float> offset(3 * (size_t)V);
    for (float &o : offset)
        o = jitter(rng);
    for (uint32_t t = 0; t < tau; t++)
        for (uint32_t v = 0; v < V; v++) {
            const uint32_t c = truth[v];
            const double angle = 2 * M_PI * c / K;
            const double start[3] = {same_start ? 0.0 : 10.0 * c, 0.0, 0.0};
            const double vel[3] = {std::cos(angle), std::sin(angle), 0.1 * c};
            for (int k = 0; k < 3; k++)
                tr.at(t, v)[k] = (float)(start[k] + 0.2 * vel[k] * t) + offset[3 * v + k];
        }
    return tr;
}

// Random walks: no cluster structure at all.
Trajectories random_walks(uint32_t V, uint32_t tau, unsigned seed)
{
    std::mt19937 rng(seed);
    std::normal_distribution<float> step(0.0f, 0.1f);
    Trajectories tr;
    tr.V = V;
    tr.tau = tau;
    tr.xyz.resize(3 * (size_t)V * tau);
    for (uint32_t v = 0; v < V; v++)
        for (int k = 0; k < 3; k++) {
            float x = 3 * step(rng);
            for (uint32_t t = 0; t < tau; t++)
                tr.at(t, v)[k] = x += step(rng);
        }
    return tr;
}

struct KMeans {
    std::vector<uint32_t> labels;
    uint32_t groups = 0;
};

KMeans kmeans(const stm__frames_view &view, uint32_t G)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    KMeans r;
    r.labels.assign(view.num_vertices, UINT32_MAX); // a label never written shows
    REQUIRE(stm__traj_kmeans(&mem, &view, G, r.labels.data(), &r.groups) == STM_OK);
    return r;
}

// traj.h's contract: labels in [0, groups), every group non-empty, at most G groups
// (and at most V), at least one.
void require_valid(const KMeans &r, uint32_t G)
{
    const uint32_t V = (uint32_t)r.labels.size();
    INFO(r.groups << " groups for G = " << G << ", V = " << V);
    REQUIRE(r.groups >= 1);
    REQUIRE(r.groups <= std::max<uint32_t>(1, std::min(G, V)));
    std::vector<uint32_t> size(r.groups, 0);
    for (uint32_t v = 0; v < V; v++) {
        INFO("vertex " << v);
        REQUIRE(r.labels[v] < r.groups);
        size[r.labels[v]]++;
    }
    for (uint32_t g = 0; g < r.groups; g++) {
        INFO("group " << g);
        REQUIRE(size[g] > 0);
    }
}

// a and b put the same vertices together: equal up to a renaming of the labels.
bool same_partition(const std::vector<uint32_t> &a, const std::vector<uint32_t> &b)
{
    std::map<uint32_t, uint32_t> ab, ba;
    if (a.size() != b.size())
        return false;
    for (size_t i = 0; i < a.size(); i++)
        if (ab.emplace(a[i], b[i]).first->second != b[i] ||
            ba.emplace(b[i], a[i]).first->second != a[i])
            return false;
    return true;
}

} // namespace

TEST_CASE("k-means gives at most G groups, none empty, every label in range",
          "[traj][kmeans]")
{
    const Animation dance = stmtest::load_dataset("robot-dance", 40);
    const stm__frames_view real{dance.xyz.data(), 3 * (size_t)dance.num_vertices,
                                (uint32_t)dance.num_frames, dance.num_vertices};
    const Trajectories walks = random_walks(300, 23, 5);
    std::vector<uint32_t> truth;
    const Trajectories three = clustered(90, 30, 3, false, truth, 2);
    for (uint32_t G : {1u, 2u, 3u, 7u, 16u, 64u}) {
        INFO("G = " << G);
        require_valid(kmeans(real, G), G);
        require_valid(kmeans(walks.view(), G), G);
        // Three tight clusters asked for more groups: still at most G, none empty.
        require_valid(kmeans(three.view(), G), G);
    }
    // With structure-free data every group asked for is used.
    CHECK(kmeans(walks.view(), 7).groups == 7);
    CHECK(kmeans(real, 16).groups == 16);
}

TEST_CASE("k-means depends only on the trajectories", "[traj][kmeans]")
{
    const Trajectories walks = random_walks(500, 40, 9);
    const KMeans a = kmeans(walks.view(), 8), b = kmeans(walks.view(), 8);
    CHECK(a.groups == b.groups);
    CHECK(a.labels == b.labels);
    // The same frames in a buffer with a wider stride (as the encoder's ring buffer
    // is), with garbage between the frames.
    const size_t stride = 3 * (size_t)walks.V + 11;
    std::vector<float> wide(stride * walks.tau, 1e6f);
    for (uint32_t t = 0; t < walks.tau; t++)
        std::copy(walks.xyz.begin() + 3 * (size_t)walks.V * t,
                  walks.xyz.begin() + 3 * (size_t)walks.V * (t + 1), wide.begin() + stride * t);
    const stm__frames_view strided{wide.data(), stride, walks.tau, walks.V};
    const KMeans c = kmeans(strided, 8);
    CHECK(c.groups == a.groups);
    CHECK(c.labels == a.labels);
}

TEST_CASE("k-means recovers well-separated trajectory clusters exactly", "[traj][kmeans]")
{
    for (uint32_t K : {2u, 3u, 5u})
        for (bool same_start : {false, true})
            // 9 frames are all used; 100 are subsampled to 15.
            for (uint32_t tau : {9u, 100u}) {
                INFO(K << " clusters, " << tau << " frames"
                       << (same_start ? ", all starting at the origin" : ""));
                std::vector<uint32_t> truth;
                const Trajectories tr = clustered(200, tau, K, same_start, truth, 17 + K);
                const KMeans r = kmeans(tr.view(), K);
                CHECK(r.groups == K);
                CHECK(same_partition(r.labels, truth));
            }
}

TEST_CASE("k-means with fewer vertices than groups, and with identical trajectories",
          "[traj][kmeans]")
{
    SECTION("three distinct vertices, eight groups asked: one group each")
    {
        std::vector<uint32_t> truth;
        const Trajectories tr = clustered(3, 12, 3, false, truth, 4);
        const KMeans r = kmeans(tr.view(), 8);
        require_valid(r, 8);
        CHECK(r.groups == 3);
        CHECK(same_partition(r.labels, {0, 1, 2}));
    }
    SECTION("one vertex")
    {
        const Trajectories tr = random_walks(1, 12, 4);
        const KMeans r = kmeans(tr.view(), 5);
        CHECK(r.groups == 1);
        CHECK(r.labels == std::vector<uint32_t>{0});
    }
    SECTION("G of 0 and 1 give one group")
    {
        const Trajectories tr = random_walks(50, 12, 4);
        for (uint32_t G : {0u, 1u}) {
            const KMeans r = kmeans(tr.view(), G);
            CHECK(r.groups == 1);
            CHECK(r.labels == std::vector<uint32_t>(50, 0));
        }
    }
    SECTION("identical trajectories make one group")
    {
        const Trajectories one = random_walks(1, 30, 6);
        Trajectories tr;
        tr.V = 40;
        tr.tau = one.tau;
        for (uint32_t t = 0; t < tr.tau; t++)
            for (uint32_t v = 0; v < tr.V; v++)
                tr.xyz.insert(tr.xyz.end(), one.xyz.begin() + 3 * t,
                              one.xyz.begin() + 3 * t + 3);
        const KMeans r = kmeans(tr.view(), 6);
        CHECK(r.groups == 1);
        CHECK(r.labels == std::vector<uint32_t>(40, 0));
    }
    SECTION("two trajectories, each repeated, make two groups")
    {
        const Trajectories two = random_walks(2, 30, 8);
        Trajectories tr;
        tr.V = 40;
        tr.tau = two.tau;
        std::vector<uint32_t> truth(tr.V);
        for (uint32_t v = 0; v < tr.V; v++)
            truth[v] = (v * 7) % 3 == 0; // interleaved, 14 and 26 vertices
        for (uint32_t t = 0; t < tr.tau; t++)
            for (uint32_t v = 0; v < tr.V; v++)
                tr.xyz.insert(tr.xyz.end(), two.xyz.begin() + 3 * (2 * t + truth[v]),
                              two.xyz.begin() + 3 * (2 * t + truth[v]) + 3);
        const KMeans r = kmeans(tr.view(), 6);
        require_valid(r, 6);
        CHECK(r.groups == 2);
        CHECK(same_partition(r.labels, truth));
    }
}

TEST_CASE("codec 3 model 1 in a file: format 1.8, the same floats as model 0, refused under "
          "a 1.7 header",
          "[traj][hostile]")
{
    // The same encode of the golden wave by 0.11.0 (model 0, format 1.7) and by this
    // library (model 1, 1.8): the codes are the same, so are the decoded floats, bit
    // for bit; model 1's stream is not longer.
    const std::string dir = std::string(STM_TEST_DATA_DIR) + "/";
    const std::vector<uint8_t> m0 = stmtest::read_file(dir + "good-wave-conn4.stm");
    const std::vector<uint8_t> m1 = stmtest::read_file(dir + "good-wave-model1.stm");
    REQUIRE(m0[10] == 7);
    REQUIRE(m1[10] == 8);
    CHECK(stmtest::decode_all(m0) == stmtest::decode_all(m1));
    CHECK(m1.size() <= m0.size());
    // A shared mesh, as the encoder writes it now.
    const stmtest::Animation a = stmtest::load_dataset("bone", 8);
    std::vector<uint8_t> bytes =
        stmtest::encode(a, {{STM_PARAM_CODEC, STM_CODEC_TRAJECTORY}, {STM_PARAM_TARGET_KG, 0.5}});
    REQUIRE(bytes[10] == 8);
    REQUIRE(stmtest::kg_error(a, stmtest::decode_all(bytes)) <= 0.5 * (1 + 1e-6));
    // Under a 1.7 header (no 1.7 writer wrote model 1) the file opens (1.7 has all its
    // chunks) and its segment is corrupt, with a detail that names the model.
    std::vector<uint8_t> old(bytes);
    stmtest::set_format_minor(old, 7);
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, old.data(), old.size()) == STM_OK);
    std::vector<float> frame(3 * (size_t)a.num_vertices);
    CHECK(stm_decoder_read_frames(dec, 0, 1, frame.data()) == STM_ERROR_CORRUPT);
    CHECK(std::string(stm_decoder_error_detail(dec)).find("model 1") != std::string::npos);
    // A newer minor version: unsupported, as a 1.7 reader says of this file.
    stmtest::set_format_minor(old, STM_FORMAT_VERSION_MINOR + 1);
    CHECK(stm_decoder_open_memory(dec, old.data(), old.size()) == STM_ERROR_UNSUPPORTED);
    stm_decoder_free(dec);
}

// The traversal written out from its definition (traj.h, traj_predict.c), to hold
// stm__traversal_build to the same arrays when its work is reorganised (issue 18: the
// lists are counted and allocated once, the search reads one array per edge).
static void check_traversal_against_definition(const stm__mem *mem, const stm__graph &graph,
                                               const stm__tri_mesh &tri,
                                               const std::vector<uint32_t> &verts)
{
    const uint32_t NONE = UINT32_MAX, n = (uint32_t)verts.size();
    std::vector<uint32_t> local(graph.num_vertices, NONE), pos(graph.num_vertices, NONE);
    for (uint32_t i = 0; i < n; i++)
        local[verts[i]] = i;
    // Breadth first from the smallest unvisited vertex, neighbours in adjacency order.
    std::vector<uint32_t> order;
    for (uint32_t s = 0; s < n; s++) {
        if (pos[verts[s]] != NONE)
            continue;
        pos[verts[s]] = (uint32_t)order.size();
        order.push_back(s);
        for (size_t head = order.size() - 1; head < order.size(); head++) {
            const uint32_t gv = verts[order[head]];
            for (size_t e = graph.start[gv]; e < graph.start[gv + 1]; e++) {
                const uint32_t w = graph.adj[e];
                if (local[w] != NONE && pos[w] == NONE) {
                    pos[w] = (uint32_t)order.size();
                    order.push_back(local[w]);
                }
            }
        }
    }
    auto in_group = [&](uint32_t t) {
        const uint32_t *tv = tri.tris + 3 * (size_t)t;
        return pos[tv[0]] != NONE && pos[tv[1]] != NONE && pos[tv[2]] != NONE;
    };
    // Edge ids: first met in group order, from the lower end.
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> id;
    for (uint32_t s = 0; s < n; s++) {
        const uint32_t u = verts[s];
        for (size_t x = tri.start[u]; x < tri.start[u + 1]; x++) {
            const uint32_t t = tri.inc[x], *tv = tri.tris + 3 * (size_t)t;
            if (!in_group(t))
                continue;
            const unsigned cu = tv[0] == u ? 0 : tv[1] == u ? 1 : 2;
            for (unsigned c = 0; c < 3; c++) { // the edge opposite c, from its lower end u
                if (c == cu)
                    continue;
                const uint32_t w = tv[3 - c - cu];
                if (w > u && !id.count({u, w}))
                    id.emplace(std::make_pair(u, w), (uint32_t)id.size());
            }
        }
    }
    auto edge_id = [&](uint32_t a, uint32_t b) { return id.at({std::min(a, b), std::max(a, b)}); };
    std::vector<size_t> nb_start, pg_start, up_start;
    std::vector<uint32_t> nb, pg, up;
    for (uint32_t i = 0; i < n; i++) {
        const uint32_t gv = verts[order[i]];
        nb_start.push_back(nb.size());
        pg_start.push_back(pg.size() / 3);
        up_start.push_back(up.size());
        for (size_t e = graph.start[gv]; e < graph.start[gv + 1]; e++)
            if (pos[graph.adj[e]] < i)
                nb.push_back(pos[graph.adj[e]]);
        for (size_t x = tri.start[gv]; x < tri.start[gv + 1]; x++) {
            const uint32_t t = tri.inc[x], *tv = tri.tris + 3 * (size_t)t;
            if (!in_group(t))
                continue;
            const unsigned c = tv[0] == gv ? 0 : tv[1] == gv ? 1 : 2;
            const uint32_t a = tv[(c + 1) % 3], b = tv[(c + 2) % 3], e = edge_id(a, b);
            up.push_back(e);
            if (pos[a] < i && pos[b] < i) {
                pg.push_back(e);
                pg.push_back(pos[a]);
                pg.push_back(pos[b]);
            }
        }
    }
    nb_start.push_back(nb.size());
    pg_start.push_back(pg.size() / 3);
    up_start.push_back(up.size());

    stm__traversal trav;
    REQUIRE(stm__traversal_build(mem, &graph, &tri, verts.data(), n, &trav) == STM_OK);
    REQUIRE(trav.n == n);
    REQUIRE(trav.num_edges == id.size());
    REQUIRE(std::equal(order.begin(), order.end(), trav.order));
    REQUIRE(std::equal(nb_start.begin(), nb_start.end(), trav.nb_start));
    REQUIRE(std::equal(pg_start.begin(), pg_start.end(), trav.pg_start));
    REQUIRE(std::equal(up_start.begin(), up_start.end(), trav.up_start));
    REQUIRE(std::equal(nb.begin(), nb.end(), trav.nb));
    REQUIRE(std::equal(pg.begin(), pg.end(), trav.pg));
    REQUIRE(std::equal(up.begin(), up.end(), trav.up));
    stm__traversal_free(mem, &trav);
}

TEST_CASE("the traversal's lists are those of their definition", "[traj][predict]")
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    std::mt19937 rng(18);
    for (int m = 0; m < 2; m++) {
        // A shared mesh, then a random one of triangles, quads, polygons and lines on
        // few vertices (hubs, repeated and degenerate cells).
        uint32_t nv;
        std::vector<uint8_t> types;
        std::vector<uint32_t> offsets{0}, pts;
        if (m == 0) {
            const Animation a = stmtest::load_dataset("robot-dance", 2);
            nv = a.num_vertices;
            types = a.cell_types;
            offsets = a.cell_offsets;
            pts = a.connectivity;
        } else {
            nv = 300;
            std::uniform_int_distribution<uint32_t> vd(0, nv - 1), kind(0, 9);
            for (int c = 0; c < 2000; c++) {
                const uint32_t k = kind(rng);
                const uint8_t type = k < 6 ? STM_CELL_TRIANGLE : k < 8 ? STM_CELL_QUAD
                                     : k < 9 ? STM_CELL_POLYGON : STM_CELL_LINE;
                const uint32_t np = type == STM_CELL_TRIANGLE ? 3 : type == STM_CELL_QUAD ? 4
                                    : type == STM_CELL_POLYGON ? 6 : 2;
                const uint32_t base = vd(rng) % (nv - 8);
                for (uint32_t p = 0; p < np; p++) // near ids, sometimes one far or repeated
                    pts.push_back(c % 17 == 0 ? 5 : rng() % 9 == 0 ? vd(rng) : base + rng() % 8);
                types.push_back(type);
                offsets.push_back((uint32_t)pts.size());
            }
        }
        INFO("mesh " << m);
        stm__cells cells;
        REQUIRE(stm__cells_copy(&mem, &cells, nv, types.size(), types.data(), offsets.data(),
                                pts.data(), nullptr) == STM_OK);
        stm__graph graph;
        REQUIRE(stm__graph_build(&mem, &graph, nv, cells.num_cells, cells.types, cells.offsets,
                                 cells.points) == STM_OK);
        stm__tri_mesh tri;
        REQUIRE(stm__tri_mesh_build(&mem, &cells, nv, &tri) == STM_OK);
        for (int g = 0; g < 4; g++) {
            INFO("group " << g);
            std::vector<uint32_t> verts;
            for (uint32_t v = 0; v < nv; v++)
                if (g == 0 || (g == 1 && (v % 3 == 0 || v < nv / 2)) ||
                    (g == 2 && rng() % 2) || (g == 3 && v % 7 == 1))
                    verts.push_back(v);
            check_traversal_against_definition(&mem, graph, tri, verts);
        }
        stm__tri_mesh_free(&mem, &tri);
        stm__graph_free(&mem, &graph);
        stm__cells_free(&mem, &cells);
    }
}
