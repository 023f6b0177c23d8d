// Round trips on the shared animations (../shared/data) and on synthetic ones: the
// error stays within what omega and the quantization allow, one-frame decoding equals
// full decoding, and streaming in any batch size gives the same stream.
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

using namespace stmtest;

// With one vertex group per segment, the group's per-frame centroid is the KG
// denominator's E(A), so the energy PCA drops, (1 - omega) of the centred energy
// at most (Eq. 5, Section 4.4), bounds KG by 100 sqrt(1 - omega).  The slack covers
// float32 storage of the factors.
static double kg_bound(double omega)
{
    return 100.0 * std::sqrt(1.0 - omega) * 1.001 + 1e-3;
}

TEST_CASE("every shared data set round-trips within the omega bound", "[roundtrip][data]")
{
    for (const auto &name : dataset_names()) {
        DYNAMIC_SECTION(name)
        {
            Animation a = load_dataset(name);
            for (int mode : {0, 1})
                for (double omega : {0.99, 0.9999}) {
                    auto bytes =
                        encode(a, {{STM_PARAM_MODE, mode}, {STM_PARAM_OMEGA, omega}}, 16);
                    auto out = decode_all(bytes);
                    double kg = kg_error(a, out);
                    double bpvf = stm_metric_bpvf(bytes.size(), a.num_vertices, a.num_frames);
                    INFO(name << " mode " << mode << " omega " << omega << ": KG " << kg
                              << "% at " << bpvf << " bpvf");
                    // The bound holds for any vertex grouping: each group keeps omega
                    // of its own energy (pca.c), and the energies about the group
                    // centroids sum to at most the energy about the mesh centroid.
                    CHECK(kg <= kg_bound(omega));
                    // At omega 0.99 the factors are far smaller than the frames; at
                    // 0.9999 short blocks keep nearly every component and float32
                    // factors can cost more than the raw frames (horse-gallop: about
                    // 46 bpvf), which is the paper's storage, reported, not hidden.
                    // The adaptive mode keeps omega per group, so more components
                    // at the same omega (and a lower KG): bounded by the raw 32.
                    if (omega == 0.99)
                        CHECK(bpvf < (mode == 0 ? 16.0 : 32.0));
                }
        }
    }
}

TEST_CASE("quantized payloads stay close to the float32 payload", "[roundtrip][data]")
{
    for (const auto &name : {"bone", "robot-dance", "vellum-cloth"}) {
        DYNAMIC_SECTION(name)
        {
            Animation a = load_dataset(name);
            auto f32 = encode(a, {{STM_PARAM_OMEGA, 0.999}});
            double kg_f32 = kg_error(a, decode_all(f32));
            for (int bits : {16, 12, 8}) {
                auto q = encode(a, {{STM_PARAM_OMEGA, 0.999}, {STM_PARAM_QUANT_BITS, bits}});
                double kg_q = kg_error(a, decode_all(q));
                INFO(name << " bits " << bits << ": KG " << kg_q << "% vs float32 " << kg_f32
                          << "%, bytes " << q.size() << " vs " << f32.size());
                // The quantization noise of b bits over a run's range adds
                // about 2^-b of each factor's range; a bound of 2^(12-b) percent
                // of KG on top of the float32 error is loose at 16 bits and
                // tight at 8.
                CHECK(kg_q <= kg_f32 + std::ldexp(100.0, -int(bits) + 5));
                if (bits <= 16)
                    CHECK(q.size() < f32.size());
            }
        }
    }
}

TEST_CASE("one-frame decoding equals full decoding", "[roundtrip]")
{
    Animation a = load_dataset("robot-dance");
    for (int bits : {0, 12}) {
        auto bytes = encode(a, {{STM_PARAM_MODE, 0}, {STM_PARAM_QUANT_BITS, bits}, {STM_PARAM_BLOCK_FRAMES, 13}});
        auto all = decode_all(bytes);
        stm_decoder *dec;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        std::vector<uint64_t> order(a.num_frames);
        for (uint64_t i = 0; i < a.num_frames; i++)
            order[i] = i;
        std::mt19937 rng(7);
        std::shuffle(order.begin(), order.end(), rng);
        std::vector<float> frame(3 * a.num_vertices);
        for (uint64_t t : order) {
            REQUIRE(stm_decoder_read_frame(dec, t, frame.data()) == STM_OK);
            REQUIRE(std::equal(frame.begin(), frame.end(), all.begin() + t * frame.size()));
        }
        // Ranges that straddle segments.
        std::vector<float> range(20 * frame.size());
        REQUIRE(stm_decoder_read_frames(dec, 7, 20, range.data()) == STM_OK);
        REQUIRE(std::equal(range.begin(), range.end(), all.begin() + 7 * frame.size()));
        stm_decoder_free(dec);
    }
}

TEST_CASE("streaming in any batch size gives the same stream", "[roundtrip]")
{
    Animation a = make_wave(20, 15, 61);
    for (const Params &p : {Params{{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 10}},
                            Params{{STM_PARAM_MODE, 1}}}) {
        auto one = encode(a, p, 1);
        REQUIRE(encode(a, p, 3) == one);
        REQUIRE(encode(a, p, 10) == one);
        REQUIRE(encode(a, p, 61) == one);
    }
}

TEST_CASE("a higher omega keeps more components and lowers the error", "[roundtrip]")
{
    Animation a = load_dataset("vellum-cloth");
    double last_kg = 1e9;
    size_t last_size = 0;
    for (double omega : {0.9, 0.99, 0.999, 0.99999}) {
        auto bytes = encode(a, {{STM_PARAM_OMEGA, omega}});
        double kg = kg_error(a, decode_all(bytes));
        INFO("omega " << omega << " KG " << kg << " bytes " << bytes.size());
        // Neighbouring omegas may keep the same components: monotone, not strict.
        CHECK(kg <= last_kg);
        CHECK(bytes.size() >= last_size);
        last_kg = kg;
        last_size = bytes.size();
    }
    auto low = encode(a, {{STM_PARAM_OMEGA, 0.9}});
    CHECK(kg_error(a, decode_all(low)) > 2 * last_kg);
    CHECK(low.size() < last_size);
}

TEST_CASE("omega 1 reproduces the frames to float precision", "[roundtrip]")
{
    Animation a = make_wave(12, 10, 20);
    auto out = decode_all(encode(a, {{STM_PARAM_MODE, 0}, {STM_PARAM_OMEGA, 1.0}, {STM_PARAM_BLOCK_FRAMES, 20}}));
    double max_err = 0, diag = 0;
    REQUIRE(stm_metric_max_error(a.num_vertices, a.num_frames, a.xyz.data(), out.data(),
                                 &max_err, &diag) == STM_OK);
    CHECK(max_err <= 1e-5 * diag);
}

TEST_CASE("edge cases of the input encode correctly", "[roundtrip]")
{
    SECTION("one vertex, no cells")
    {
        Animation a;
        a.num_vertices = 1;
        a.num_frames = 5;
        a.xyz = {0, 0, 0, 1, 2, 3, 2, 4, 6, 3, 6, 9, 4, 8, 12};
        auto out = decode_all(encode(a, {}));
        // One vertex is its own centroid: the centres carry it exactly.
        REQUIRE(out == a.xyz);
    }
    SECTION("one frame")
    {
        Animation a = make_wave(4, 4, 1);
        auto out = decode_all(encode(a, {}));
        double err = 0;
        REQUIRE(stm_metric_max_error(a.num_vertices, 1, a.xyz.data(), out.data(), &err,
                                     nullptr) == STM_OK);
        CHECK(err < 1e-5);
    }
    SECTION("a static mesh far from the origin")
    {
        Animation a = make_wave(8, 8, 30);
        for (uint64_t f = 1; f < a.num_frames; f++)
            std::copy(a.frame(0), a.frame(0) + 3 * a.num_vertices,
                      a.xyz.begin() + f * 3 * a.num_vertices);
        for (float &c : a.xyz)
            c += 1000.0f;
        auto out = decode_all(encode(a, {}));
        double err = 0;
        REQUIRE(stm_metric_max_error(a.num_vertices, a.num_frames, a.xyz.data(), out.data(),
                                     &err, nullptr) == STM_OK);
        CHECK(err < 1e-3);
    }
}
