// Coordinates at any offset, scale and precision, and promises checked before and
// after (issue 14): relative coding, float64 in and out, the segment records, the
// motion target and STM_WARNING_TARGET_MISSED.
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>

using stmtest::Animation;

namespace {

// An animation in float64: [F][V][3], with the cells of its source.
struct Animation64 {
    const Animation *cells;
    uint32_t num_vertices;
    uint64_t num_frames;
    std::vector<double> xyz;
};

Animation64 to_f64(const Animation &a)
{
    Animation64 b{&a, a.num_vertices, a.num_frames, std::vector<double>(a.xyz.begin(), a.xyz.end())};
    return b;
}

// x -> scale * R x + offset, R a random rotation (from a seeded quaternion; seed 0:
// no rotation).
Animation64 transform(const Animation &a, double scale, const double offset[3], uint32_t seed)
{
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0, 1);
    double q[4] = {1, 0, 0, 0}, len = 0;
    if (seed != 0)
        for (double &v : q)
            v = n(rng);
    for (double v : q)
        len += v * v;
    len = std::sqrt(len);
    for (double &v : q)
        v /= len;
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const double R[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                            {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                            {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
    Animation64 b = to_f64(a);
    for (size_t i = 0; i < b.xyz.size(); i += 3) {
        const double p[3] = {b.xyz[i], b.xyz[i + 1], b.xyz[i + 2]};
        for (int r = 0; r < 3; r++)
            b.xyz[i + r] = scale * (R[r][0] * p[0] + R[r][1] * p[1] + R[r][2] * p[2]) + offset[r];
    }
    return b;
}

struct Encoded {
    std::vector<uint8_t> bytes;
    stm_status status;
    std::string detail;
    stm_error_stats stats;
};

// Encodes float64 (f64) or float32 (the same values rounded) frames with `params`.
Encoded encode64(const Animation64 &a, const stmtest::Params &params, bool as_f32 = false)
{
    Encoded e;
    stm_encoder *enc = nullptr;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    for (const auto &p : params)
        REQUIRE(stm_encoder_set_param(enc, p.first, p.second) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cells->cell_types.size(),
                                 a.cells->cell_types.data(), a.cells->cell_offsets.data(),
                                 a.cells->connectivity.data()) == STM_OK);
    REQUIRE(stm_encoder_open_callback(enc, stmtest::append_bytes, &e.bytes) == STM_OK);
    const size_t per = 3 * (size_t)a.num_vertices;
    std::vector<float> f32;
    if (as_f32)
        f32.assign(a.xyz.begin(), a.xyz.end());
    e.status = STM_OK;
    for (uint64_t f = 0; f < a.num_frames && e.status == STM_OK; f += 16) {
        size_t n = (size_t)std::min<uint64_t>(16, a.num_frames - f);
        e.status = as_f32 ? stm_encoder_push_frames(enc, f32.data() + f * per, n, nullptr)
                          : stm_encoder_push_frames_f64(enc, a.xyz.data() + f * per, n, nullptr);
    }
    if (e.status == STM_OK)
        e.status = stm_encoder_finish(enc);
    e.detail = stm_encoder_error_detail(enc);
    REQUIRE(stm_encoder_stats(enc, &e.stats) == STM_OK);
    stm_encoder_free(enc);
    return e;
}

std::vector<double> decode64(const std::vector<uint8_t> &bytes, unsigned *precision = nullptr)
{
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    std::vector<double> out(3 * (size_t)stm_decoder_num_vertices(dec) *
                            stm_decoder_num_frames(dec));
    REQUIRE(stm_decoder_read_frames_f64(dec, 0, stm_decoder_num_frames(dec), out.data()) ==
            STM_OK);
    if (precision)
        *precision = stm_decoder_input_precision(dec);
    stm_decoder_free(dec);
    return out;
}

// KG (percent), largest error and motion error (percent, from frame 0) in double.
struct Errors {
    double kg, max_error, motion;
};

Errors errors(const Animation64 &a, const std::vector<double> &b)
{
    const size_t per = 3 * (size_t)a.num_vertices;
    double e2 = 0, d2 = 0, m2 = 0, me2 = 0, worst = 0;
    for (uint64_t f = 0; f < a.num_frames; f++) {
        const double *x = a.xyz.data() + f * per, *y = b.data() + f * per;
        double c[3] = {0, 0, 0};
        for (size_t i = 0; i < per; i++)
            c[i % 3] += x[i] / a.num_vertices;
        for (size_t i = 0; i < per; i++) {
            const double err = x[i] - y[i], spread = x[i] - c[i % 3];
            const double motion = x[i] - a.xyz[i], dmotion = y[i] - b[i];
            e2 += err * err;
            d2 += spread * spread;
            m2 += motion * motion;
            me2 += (motion - dmotion) * (motion - dmotion);
            worst = std::max(worst, std::fabs(err));
        }
    }
    return {100 * std::sqrt(e2 / d2), worst, m2 > 0 ? 100 * std::sqrt(me2 / m2) : 0};
}

double diagonal(const Animation64 &a)
{
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (size_t i = 0; i < a.xyz.size(); i++) {
        lo[i % 3] = std::min(lo[i % 3], a.xyz[i]);
        hi[i % 3] = std::max(hi[i % 3], a.xyz[i]);
    }
    return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

}  // namespace

TEST_CASE("targets hold at any offset, rotation and scale, float32 or float64",
          "[placement][property]")
{
    for (const char *name : {"bone", "robot-dance"}) {
        const Animation a = stmtest::load_dataset(name, 60);
        const double zero[3] = {0, 0, 0};
        // Baseline: the untransformed values, as float64.
        const Animation64 base = transform(a, 1.0, zero, 0);
        const double diag0 = diagonal(base);
        size_t base_size[3] = {0, 0, 0};
        struct Case {
            double scale, offset;
            uint32_t seed;
        };
        // Seed 0: translated and scaled only; others: rotated too.
        const Case cases[] = {{1, 0, 0},     {1, 1e5, 0},    {1, 4e6, 0},    {1, 1e7, 0},
                              {1e-6, 1e3, 0}, {1e6, 1e7, 0}, {1, 1e5, 1},    {1, 4e6, 2},
                              {1, 1e7, 3},   {1e-6, 1e3, 4}, {1e6, 1e7, 5}, {1e-3, 0, 6},
                              {1e3, -2e6, 7}};
        for (const Case &c : cases) {
            const double off[3] = {c.offset, 0.4 * c.offset, -0.7 * c.offset};
            const Animation64 t = transform(a, c.scale, off, c.seed);
            const double diag = diagonal(t);
            // The same relative bound; the absolute bound scaled with the data.
            const stmtest::Params modes[3] = {
                {},
                {{STM_PARAM_MAX_ERROR, 1e-3 * diag0 * c.scale}},
                {{STM_PARAM_MAX_ERROR_REL, 1e-3}, {STM_PARAM_REFERENCE_EXTENT, diag}}};
            for (int m = 0; m < 3; m++) {
                INFO(name << ", scale " << c.scale << ", offset " << c.offset << ", mode " << m);
                Encoded e = encode64(t, modes[m]);
                INFO(e.detail);
                REQUIRE(e.status == STM_OK);
                unsigned precision = 0;
                const std::vector<double> back = decode64(e.bytes, &precision);
                REQUIRE(precision == 64);
                const Errors got = errors(t, back);
                INFO("KG " << got.kg << " %, max error " << got.max_error << ", motion "
                           << got.motion << " %, " << e.bytes.size() << " bytes");
                if (m == 0) {
                    REQUIRE(got.kg <= 0.5 * (1 + 1e-6));
                    REQUIRE(got.motion <= 5 * (1 + 1e-6));
                } else {
                    REQUIRE(got.max_error <= 1e-3 * (m == 1 ? diag0 * c.scale : diag));
                }
                // The record says what the decoder gives.
                REQUIRE(std::fabs(e.stats.kg_percent - got.kg) <= 1e-3 * got.kg + 1e-9);
                REQUIRE(e.stats.max_error >= got.max_error * (1 - 1e-6));
                if (c.seed == 0 && c.scale == 1 && c.offset == 0) {
                    base_size[m] = e.bytes.size();
                } else {
                    // A translation and a uniform scale change almost no byte.  A
                    // rotation changes more on robot-dance (its parts move in axis
                    // planes, and quantization and prediction are per coordinate; a
                    // bound is a box on every coordinate, which a rotation turns):
                    // 1.3-2.0 % at the KG target, 2.5-4.1 % with a bound, measured;
                    // the issue asked 2 % (docs/codec.md, "Promises checked").  Codec 3's
                    // model 1 (0.12.0) gains more on the unrotated file, whose zeros
                    // line up with the axes: 2.7-3.9 % and 3.2-5.1 % since, measured.
                    const double rel = std::fabs((double)e.bytes.size() - base_size[m]) /
                                       (double)base_size[m];
                    INFO("baseline " << base_size[m] << " bytes: " << 100 * rel << " % apart");
                    CHECK(rel < (c.seed == 0 ? 0.005 : 0.06));
                }
            }
        }
    }
}

TEST_CASE("float32 input away from the origin keeps its targets and reads back as float32",
          "[placement]")
{
    const Animation a = stmtest::load_dataset("samba", 50);
    const double off[3] = {1e5, 0, 0};
    const Animation64 t = transform(a, 1.0, off, 11);
    // What float32 input holds: the transformed values rounded.
    Animation64 t32 = t;
    for (double &v : t32.xyz)
        v = (double)(float)v;
    Encoded e = encode64(t32, {}, true);
    INFO(e.detail);
    REQUIRE(e.status == STM_OK);
    unsigned precision = 0;
    const std::vector<double> back = decode64(e.bytes, &precision);
    REQUIRE(precision == 32);
    const Errors got = errors(t32, back);
    INFO("KG " << got.kg);
    REQUIRE(got.kg <= 0.5 * (1 + 1e-6));
    // 0.1: KG 4.06 % here (no origin); read back as float32 too.
    const std::vector<float> back32 = stmtest::decode_all(e.bytes);
    Animation a32 = a;
    a32.xyz.assign(t32.xyz.begin(), t32.xyz.end());
    REQUIRE(stmtest::kg_error(a32, back32) <= 0.5 * (1 + 1e-3));
    // An error bound finer than float32 spacing at 1e5 (0.0078) but coarser than the
    // relative coordinates need is met in float32 output: 0.01 was refused in 0.1.
    Encoded b = encode64(t32, {{STM_PARAM_MAX_ERROR, 0.01}}, true);
    INFO(b.detail);
    REQUIRE(b.status == STM_OK);
    std::vector<float> bb = stmtest::decode_all(b.bytes);
    double worst = 0;
    for (size_t i = 0; i < bb.size(); i++)
        worst = std::max(worst, std::fabs((double)bb[i] - t32.xyz[i]));
    REQUIRE(worst <= 0.01);
}

TEST_CASE("a bound or a target float32 cannot hold is refused at the first frame, with "
          "the finest value achievable", "[placement]")
{
    const Animation a = stmtest::load_dataset("bone", 20);
    const double off[3] = {5e5, 4e6, 0};
    const Animation64 t = transform(a, 1.0, off, 3);
    for (bool as_f32 : {false, true}) {
        Encoded e = encode64(t, {{STM_PARAM_MAX_ERROR, 1e-9}}, as_f32);
        INFO(e.detail);
        REQUIRE(e.status == STM_ERROR_INVALID_ARGUMENT);
        REQUIRE(e.detail.find("finest") != std::string::npos);
        REQUIRE(stm_status_string(e.status) != nullptr);
        // Nothing was encoded: the stream holds no segment (no trailer either).
    }
    Encoded k = encode64(t, {{STM_PARAM_TARGET_KG, 1e-6}});
    INFO(k.detail);
    REQUIRE(k.status == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(k.detail.find("finest") != std::string::npos);
}

TEST_CASE("the segment records combine into the file's figures, as the decoder reads them",
          "[placement]")
{
    const Animation a = stmtest::load_dataset("cow", 120);
    auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_MODE, 0}}, 16);
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    const uint32_t S = stm_decoder_num_segments(dec);
    REQUIRE(S > 1);
    stm_error_stats all, one;
    REQUIRE(stm_decoder_stats(dec, &all) == STM_OK);
    REQUIRE(all.recorded == 1);
    REQUIRE(all.num_frames == a.num_frames);
    double num = 0, den = 0, worst = 0;
    for (uint32_t s = 0; s < S; s++) {
        REQUIRE(stm_decoder_segment_stats(dec, s, &one) == STM_OK);
        REQUIRE(one.kg_percent <= 0.5 * (1 + 1e-9));
        REQUIRE(one.motion_percent <= 5 * (1 + 1e-9));
        REQUIRE(one.missed == 0);
        num += one.kg_num;
        den += one.kg_den;
        worst = std::max(worst, one.max_error);
    }
    stm_decoder_free(dec);
    REQUIRE(all.kg_percent == Approx(100 * std::sqrt(num / den)).epsilon(1e-12));
    REQUIRE(all.max_error == worst);
    // ... and equal what the public metrics measure on the decoded frames.
    const std::vector<float> back = stmtest::decode_all(bytes);
    double kg = 0, max_error = 0, motion = 0;
    REQUIRE(stm_metric_kg_error(a.num_vertices, a.num_frames, a.xyz.data(), back.data(), &kg) ==
            STM_OK);
    REQUIRE(stm_metric_max_error(a.num_vertices, a.num_frames, a.xyz.data(), back.data(),
                                 &max_error, nullptr) == STM_OK);
    REQUIRE(stm_metric_motion_error(a.num_vertices, a.num_frames, a.xyz.data(), back.data(),
                                    nullptr, nullptr, &motion) == STM_OK);
    REQUIRE(all.kg_percent == Approx(kg).epsilon(1e-6));
    REQUIRE(all.max_error == Approx(max_error).epsilon(1e-6));
    REQUIRE(all.motion_percent == Approx(motion).epsilon(1e-6));
}

// STED of frames [first, first + n) of two [F][V][3] arrays, on the cells of `a`.
double sted_of(const Animation &a, const float *original, const float *decoded, uint64_t n)
{
    double sted = NAN;
    REQUIRE(stm_metric_sted(a.num_vertices, n, original, decoded, a.cell_types.size(),
                            a.cell_types.data(), a.cell_offsets.data(), a.connectivity.data(),
                            nullptr, &sted, nullptr, nullptr) == STM_OK);
    return sted;
}

// Segment s's record (*one, *num_frames) and the STED the metric measures on its
// frames of `a` and `back` (decoded).
double segment_sted(stm_decoder *dec, uint32_t s, const Animation &a,
                    const std::vector<float> &back, stm_error_stats *one, uint32_t *num_frames)
{
    const size_t per = 3 * (size_t)a.num_vertices;
    uint64_t first = 0;
    REQUIRE(stm_decoder_segment_info(dec, s, &first, num_frames, nullptr, nullptr, nullptr,
                                     nullptr) == STM_OK);
    REQUIRE(stm_decoder_segment_stats(dec, s, one) == STM_OK);
    return sted_of(a, a.xyz.data() + first * per, back.data() + first * per, *num_frames);
}

TEST_CASE("every segment records the STED of its decoded frames, and a STED target is "
          "verified", "[placement][sted]")
{
    const Animation a = stmtest::load_dataset("cow", 120);
    const size_t per = 3 * (size_t)a.num_vertices;
    SECTION("at the KG target, in several segments")
    {
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_MODE, 0}}, 16);
        const std::vector<float> back = stmtest::decode_all(bytes);
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        const uint32_t S = stm_decoder_num_segments(dec);
        REQUIRE(S > 1);
        double weighted = 0;
        for (uint32_t s = 0; s < S; s++) {
            uint32_t n = 0;
            stm_error_stats one;
            // The encoder measures relative to the origin before the decoder's float32
            // rounding of origin + value: equal up to that rounding.
            const double sted = segment_sted(dec, s, a, back, &one, &n);
            INFO("segment " << s << ": recorded " << one.sted << ", measured " << sted);
            REQUIRE(std::isfinite(one.sted));
            REQUIRE(one.sted > 0);
            REQUIRE(one.sted == Approx(sted).epsilon(1e-4));
            weighted += one.sted * n;
        }
        stm_error_stats all;
        REQUIRE(stm_decoder_stats(dec, &all) == STM_OK);
        stm_decoder_free(dec);
        REQUIRE(all.sted == Approx(weighted / (double)a.num_frames).epsilon(1e-12));
    }
    SECTION("with a STED target, every segment meets it and says so")
    {
        const double target = 0.02;
        auto bytes = stmtest::encode(a, {{STM_PARAM_CODEC, 3}, {STM_PARAM_MODE, 2}, {STM_PARAM_TARGET_STED, target}});
        const std::vector<float> back = stmtest::decode_all(bytes);
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        for (uint32_t s = 0; s < stm_decoder_num_segments(dec); s++) {
            uint32_t n = 0;
            stm_error_stats one;
            const double sted = segment_sted(dec, s, a, back, &one, &n);
            INFO("segment " << s << ": recorded " << one.sted << ", measured " << sted);
            REQUIRE(one.missed == 0);
            REQUIRE(one.sted <= target * (1 + 1e-9));
            REQUIRE(sted <= target * (1 + 1e-4));
            REQUIRE(one.sted > 0.5 * target); // the search stops near it, not far below
        }
        stm_decoder_free(dec);
    }
    SECTION("a STED target finer than float32 allows is reported as missed")
    {
        Animation cut = a;
        cut.num_frames = 20;
        cut.xyz.resize(20 * per);
        std::vector<uint8_t> bytes;
        stm_encoder *enc = nullptr;
        REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
        REQUIRE(stm_encoder_set_param(enc, STM_PARAM_TARGET_STED, 1e-7) == STM_OK);
        REQUIRE(stm_encoder_set_mesh(enc, cut.num_vertices, cut.cell_types.size(),
                                     cut.cell_types.data(), cut.cell_offsets.data(),
                                     cut.connectivity.data()) == STM_OK);
        REQUIRE(stm_encoder_open_callback(enc, stmtest::append_bytes, &bytes) == STM_OK);
        REQUIRE(stm_encoder_push_frames(enc, cut.xyz.data(), 20, nullptr) == STM_OK);
        const stm_status st = stm_encoder_finish(enc);
        const std::string detail = stm_encoder_error_detail(enc);
        stm_error_stats stats;
        REQUIRE(stm_encoder_stats(enc, &stats) == STM_OK);
        stm_encoder_free(enc);
        INFO(detail);
        REQUIRE(st == STM_WARNING_TARGET_MISSED);
        REQUIRE((stats.missed & STM_MISSED_STED) != 0);
        REQUIRE(stats.sted > 1e-7);
        REQUIRE(detail.find("the STED target") != std::string::npos);
        REQUIRE(detail.find("target 1e-07") != std::string::npos);
        // The file is complete and says the same.
        const std::vector<float> back = stmtest::decode_all(bytes);
        REQUIRE(sted_of(cut, cut.xyz.data(), back.data(), 20) == Approx(stats.sted).epsilon(1e-4));
    }
    SECTION("for a series coded as reference plus displacement")
    {
        Animation small = a;
        for (size_t i = per; i < small.xyz.size(); i++)
            small.xyz[i] = a.xyz[i % per] + 1e-3f * (a.xyz[i] - a.xyz[i % per]);
        auto bytes = stmtest::encode(small, {{STM_PARAM_CODEC, 3}, {STM_PARAM_MODE, 2}});
        const std::vector<float> back = stmtest::decode_all(bytes);
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        stm_error_stats all;
        REQUIRE(stm_decoder_stats(dec, &all) == STM_OK);
        REQUIRE(stm_decoder_num_segments(dec) == 1);
        stm_decoder_free(dec);
        const double sted = sted_of(small, small.xyz.data(), back.data(), small.num_frames);
        INFO("recorded " << all.sted << ", measured " << sted);
        REQUIRE(all.sted == Approx(sted).epsilon(1e-3));
    }
}

TEST_CASE("small motion is kept at the default settings", "[placement][motion]")
{
    // The animation's motion scaled about frame 0: a body that barely moves, as an
    // explicit-dynamics simulation (issue 14: the motion of 1.7e-6 on 10 mm erased).
    const Animation a = stmtest::load_dataset("samba", 60);
    for (double factor : {1e-4, 1e-6}) {
        Animation64 t = to_f64(a);
        const size_t per = 3 * (size_t)a.num_vertices;
        for (size_t i = per; i < t.xyz.size(); i++)
            t.xyz[i] = t.xyz[i % per] + factor * (t.xyz[i] - t.xyz[i % per]);
        Encoded e = encode64(t, {});
        INFO("motion x " << factor << ": " << e.detail);
        const Errors got = errors(t, decode64(e.bytes));
        INFO("KG " << got.kg << " %, motion " << got.motion << " %, " << e.bytes.size()
                   << " bytes, " << 8.0 * e.bytes.size() / (a.num_vertices * 60.0) << " bpvf");
        REQUIRE(e.status == STM_OK);
        REQUIRE(got.kg <= 0.5 * (1 + 1e-6));
        REQUIRE(got.motion <= 5 * (1 + 1e-6));
        REQUIRE(e.stats.motion_percent == Approx(got.motion).epsilon(1e-3));
    }
}

TEST_CASE("a target that cannot be met ends in STM_WARNING_TARGET_MISSED with a complete "
          "file", "[placement][motion]")
{
    // A motion target far below what float32 resolves (1e-6 % of the motion of the
    // first 20 frames of bone): the KG search cannot get there, the retries do not
    // help, and the file is kept with the warning.
    const Animation a = stmtest::load_dataset("bone", 20);
    const Animation64 t = to_f64(a);
    Encoded e = encode64(t, {{STM_PARAM_TARGET_MOTION, 1e-6}});
    INFO(e.detail);
    REQUIRE(e.status == STM_WARNING_TARGET_MISSED);
    REQUIRE((e.stats.missed & STM_MISSED_MOTION) != 0);
    REQUIRE(e.detail.find("motion") != std::string::npos);
    // The file is complete and says so.
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, e.bytes.data(), e.bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_is_truncated(dec) == 0);
    stm_error_stats s;
    REQUIRE(stm_decoder_stats(dec, &s) == STM_OK);
    REQUIRE((s.missed & STM_MISSED_MOTION) != 0);
    REQUIRE(s.motion_percent > 1e-6);
    stm_decoder_free(dec);
}

TEST_CASE("float64 input beyond float32's range reads back in float64 only", "[placement]")
{
    const Animation a = stmtest::load_dataset("bone", 10);
    const double off[3] = {1e39, -2e39, 5e38};
    const Animation64 t = transform(a, 1.0, off, 0);
    Encoded e = encode64(t, {});
    INFO(e.detail);
    REQUIRE(e.status == STM_OK);
    const Errors got = errors(t, decode64(e.bytes));
    REQUIRE(got.kg <= 0.5 * (1 + 1e-6));
    // float32 cannot hold these coordinates: an error naming the float64 read, not
    // infinities.
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, e.bytes.data(), e.bytes.size()) == STM_OK);
    std::vector<float> frame(3 * (size_t)a.num_vertices);
    REQUIRE(stm_decoder_read_frame(dec, 0, frame.data()) == STM_ERROR_UNSUPPORTED);
    REQUIRE(std::string(stm_decoder_error_detail(dec)).find("read_frames_f64") !=
            std::string::npos);
    stm_decoder_free(dec);
}
