// The visual default (stm.h, docs/codec.md "The visual default"): with no rate control
// set, every segment as decoded has STED <= STM_VISUAL_STED, a mean vertex-normal
// error <= STM_VISUAL_NORMAL_MEAN and a 95th percentile <= STM_VISUAL_NORMAL_P95,
// KG <= STM_VISUAL_KG; the normal targets beside KG; their refusals and misses.
//
// Every promise is measured here again with the public metrics on what a reader gets,
// never taken from the encoder's own figures.
#include <catch2/catch.hpp>

#include "stm.h"
#include "test_support.hpp"

#include <cmath>
#include <string>
#include <vector>

using namespace stmtest;

namespace {

struct Encoded {
    stm_status status = STM_OK;
    std::string detail;
    std::vector<uint8_t> bytes;
    stm_error_stats stats{};
    stm_normal_error normal{};
};

Encoded encode_with(const Animation &a, const Params &params)
{
    Encoded e;
    stm_encoder *enc = nullptr;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    for (const auto &p : params)
        REQUIRE(stm_encoder_set_param(enc, p.first, p.second) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    e.status = stm_encoder_open_callback(enc, append_bytes, &e.bytes);
    if (e.status == STM_OK)
        e.status = stm_encoder_push_frames(enc, a.xyz.data(), a.num_frames, nullptr);
    if (e.status == STM_OK)
        e.status = stm_encoder_finish(enc);
    e.detail = stm_encoder_error_detail(enc);
    stm_encoder_stats(enc, &e.stats);
    REQUIRE(stm_encoder_normal_error(enc, &e.normal) == STM_OK);
    stm_encoder_free(enc);
    return e;
}

struct Measured {
    double kg = 0, sted = 0;
    stm_normal_error normal{};
};

Measured measure(const Animation &a, const std::vector<float> &back)
{
    Measured m;
    m.kg = kg_error(a, back);
    const uint8_t *types = a.cell_types.empty() ? nullptr : a.cell_types.data();
    REQUIRE(stm_metric_sted(a.num_vertices, a.num_frames, a.xyz.data(), back.data(),
                            a.cell_offsets.size() - 1, types, a.cell_offsets.data(),
                            a.connectivity.data(), nullptr, &m.sted, nullptr,
                            nullptr) == STM_OK);
    REQUIRE(stm_metric_normal_error(a.num_vertices, a.num_frames, a.xyz.data(), back.data(),
                                    a.cell_offsets.size() - 1, types, a.cell_offsets.data(),
                                    a.connectivity.data(), nullptr, &m.normal) == STM_OK);
    return m;
}

} // namespace

TEST_CASE("the default meets the visual promises on every shared data set",
          "[visual][codec]")
{
    for (const std::string &name : dataset_names()) {
        // 80 frames (one segment): the promises are per segment, and the whole
        // sequences are the benchmark's (bench/bench_core.c).
        const Animation a = load_dataset(name, 80);
        const Encoded e = encode_with(a, {});
        const Measured m = measure(a, decode_all(e.bytes));
        INFO(name << ": " << e.bytes.size() << " bytes, KG " << m.kg << " %, STED " << m.sted
                  << ", normals " << m.normal.mean_deg << " / " << m.normal.p95_deg
                  << " deg; " << e.detail);
        REQUIRE(e.status == STM_OK);
        REQUIRE(e.stats.missed == 0);
        REQUIRE(m.kg <= STM_VISUAL_KG * (1 + 1e-6));
        REQUIRE(m.sted <= STM_VISUAL_STED * (1 + 1e-6));
        REQUIRE(m.normal.mean_deg <= STM_VISUAL_NORMAL_MEAN);
        REQUIRE(m.normal.p95_deg <= STM_VISUAL_NORMAL_P95);
        // The encoder's own figures are the same measure on the same frames (relative
        // to the segment's origin for the sets away from it: float32 rounding apart).
        REQUIRE(e.normal.counted == m.normal.counted);
        REQUIRE(e.normal.mean_deg == Approx(m.normal.mean_deg).epsilon(1e-3));
        REQUIRE(e.stats.sted == Approx(m.sted).epsilon(1e-3));
        // Recorded as such: target_kg 0 (files before 0.6.0 cannot have it).
        stm_decoder *dec = nullptr;
        double kg_param = -1;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, e.bytes.data(), e.bytes.size()) == STM_OK);
        REQUIRE(stm_decoder_get_param(dec, STM_PARAM_TARGET_KG, &kg_param) == STM_OK);
        REQUIRE(kg_param == 0);
        stm_decoder_free(dec);
    }
}

TEST_CASE("0.5.0's default, asked for, keeps KG alone and shades worse", "[visual][codec]")
{
    const Animation a = load_dataset("samba", 60);
    const Encoded visual = encode_with(a, {});
    const Encoded kg = encode_with(a, {{STM_PARAM_TARGET_KG, 0.5}});
    REQUIRE(visual.status == STM_OK);
    REQUIRE(kg.status == STM_OK);
    const Measured mv = measure(a, decode_all(visual.bytes));
    const Measured mk = measure(a, decode_all(kg.bytes));
    INFO("visual " << visual.bytes.size() << " bytes, normals " << mv.normal.mean_deg
                   << "; KG 0.5: " << kg.bytes.size() << " bytes, normals "
                   << mk.normal.mean_deg << ", STED " << mk.sted);
    REQUIRE(kg.bytes.size() < visual.bytes.size());
    REQUIRE(mk.kg > 0.4);
    REQUIRE(mk.kg <= 0.5 * (1 + 1e-6));
    REQUIRE(mk.normal.mean_deg > STM_VISUAL_NORMAL_MEAN); // what the issue measured
    REQUIRE(mk.sted > STM_VISUAL_STED);
    REQUIRE(kg.normal.counted == 0); // nothing asked the encoder to measure normals
    double def = -1;
    REQUIRE(stm_param_bounds(STM_PARAM_TARGET_KG, nullptr, nullptr, &def) == STM_OK);
    REQUIRE(def == 0);
}

TEST_CASE("normal targets tighten a KG target, are refused with a step or a bound, and a "
          "miss is reported", "[visual][codec]")
{
    const Animation a = load_dataset("bone", 40);
    SECTION("beside a KG target")
    {
        const Encoded e = encode_with(a, {{STM_PARAM_TARGET_KG, 1.0},
                                          {STM_PARAM_TARGET_NORMAL, 0.4},
                                          {STM_PARAM_TARGET_NORMAL_P95, 1.2}});
        INFO(e.detail);
        REQUIRE(e.status == STM_OK);
        const Measured m = measure(a, decode_all(e.bytes));
        REQUIRE(m.normal.mean_deg <= 0.4);
        REQUIRE(m.normal.p95_deg <= 1.2);
        const Measured loose = measure(a, decode_all(encode_with(a, {{STM_PARAM_TARGET_KG,
                                                                      1.0}}).bytes));
        REQUIRE(loose.normal.mean_deg > 0.4); // the target did tighten it
    }
    SECTION("with a step or a bound: refused at open, naming it")
    {
        for (stm_param control : {STM_PARAM_STEP, STM_PARAM_MAX_ERROR, STM_PARAM_MAX_ERROR_REL}) {
            const Encoded e = encode_with(a, {{control, 1e-3}, {STM_PARAM_TARGET_NORMAL, 1}});
            INFO(stm_param_name(control) << ": " << e.detail);
            REQUIRE(e.status == STM_ERROR_INVALID_ARGUMENT);
            REQUIRE(e.detail.find("target_normal") != std::string::npos);
            REQUIRE(e.bytes.empty());
        }
    }
    SECTION("out of reach: STM_WARNING_TARGET_MISSED, the file complete")
    {
        const Encoded e = encode_with(a, {{STM_PARAM_TARGET_KG, 1.0},
                                          {STM_PARAM_TARGET_NORMAL, 1e-7}});
        INFO(e.detail);
        REQUIRE(e.status == STM_WARNING_TARGET_MISSED);
        REQUIRE((e.stats.missed & STM_MISSED_NORMAL) != 0);
        REQUIRE(e.detail.find("vertex-normal") != std::string::npos);
        // The file reads (format 1.2's records hold bits 0-3 only: a 0.5.0 reader
        // refuses others), every frame decodes.
        const std::vector<float> back = decode_all(e.bytes);
        REQUIRE(back.size() == a.xyz.size());
    }
    SECTION("on a point cloud nothing is measured and nothing is promised")
    {
        Animation cloud = a;
        cloud.cell_types.clear();
        cloud.cell_offsets = {0};
        cloud.connectivity.clear();
        const Encoded e = encode_with(cloud, {});
        INFO(e.detail);
        REQUIRE(e.status == STM_OK);
        REQUIRE(e.normal.counted == 0);
        REQUIRE(std::isnan(e.normal.mean_deg));
        REQUIRE(kg_error(cloud, decode_all(e.bytes)) <= STM_VISUAL_KG * (1 + 1e-6));
    }
}
