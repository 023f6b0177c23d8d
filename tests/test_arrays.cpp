// Point and cell arrays beside the positions (format 1.3, issue 15): every dtype round
// trips, exact storage bit for bit, bounded storage within its bound on every value,
// random access, segments, the API's refusals, streams cut short or damaged.
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

using namespace stmtest;

namespace {

struct ArraySpec {
    std::string name;
    stm_association assoc;
    stm_dtype dtype;
    uint32_t components;
    uint32_t flags;
    double max_error = 0, max_error_rel = 0, reference_range = 0;
    double rms_error = 0, rms_error_rel = 0, rms_range = 0;  // stm_encoder_set_array_target_rms
    std::vector<uint8_t> values;  // frames x tuples x components elements (1 frame if static)
};

size_t tuples_of(const Animation &a, const ArraySpec &s)
{
    return s.assoc == STM_POINT_DATA ? a.num_vertices : a.cell_types.size();
}

// Values of a dtype that move smoothly over frames, with the dtype's extremes here
// and there (and NaN, infinities and -0 for floats).
std::vector<uint8_t> make_values(stm_dtype dtype, size_t frames, size_t tuples, uint32_t comps,
                                 uint32_t seed, bool specials)
{
    size_t n = frames * tuples * comps, es = stm_dtype_size(dtype);
    std::vector<uint8_t> out(n * es);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> noise(-1, 1);
    for (size_t k = 0; k < n; k++) {
        size_t f = k / (tuples * comps), i = (k / comps) % tuples, c = k % comps;
        double smooth = 100.0 * std::sin(0.05 * (double)i + 0.3 * (double)c) +
                        3.0 * (double)f + noise(rng);
        uint8_t *p = out.data() + k * es;
        bool special = specials && (k % 97 == 5);
        switch (dtype) {
        case STM_DTYPE_INT8: { int8_t v = special ? INT8_MIN : (int8_t)((int)smooth % 100); std::memcpy(p, &v, 1); break; }
        case STM_DTYPE_UINT8: { uint8_t v = special ? 255 : (uint8_t)((int)std::fabs(smooth) % 200); std::memcpy(p, &v, 1); break; }
        case STM_DTYPE_INT16: { int16_t v = special ? INT16_MAX : (int16_t)(smooth * 10); std::memcpy(p, &v, 2); break; }
        case STM_DTYPE_UINT16: { uint16_t v = special ? 65535 : (uint16_t)(std::fabs(smooth) * 10); std::memcpy(p, &v, 2); break; }
        case STM_DTYPE_INT32: { int32_t v = special ? INT32_MIN : (int32_t)(smooth * 1000); std::memcpy(p, &v, 4); break; }
        case STM_DTYPE_UINT32: { uint32_t v = special ? UINT32_MAX : (uint32_t)(i * 7 + f); std::memcpy(p, &v, 4); break; }
        case STM_DTYPE_INT64: { int64_t v = special ? INT64_MIN : (int64_t)(smooth * 1e6); std::memcpy(p, &v, 8); break; }
        case STM_DTYPE_UINT64: { uint64_t v = special ? UINT64_MAX : (uint64_t)(i * 1000003ull + f); std::memcpy(p, &v, 8); break; }
        case STM_DTYPE_FLOAT32: {
            float v = (float)smooth;
            if (special) {
                const float sp[4] = {std::numeric_limits<float>::quiet_NaN(),
                                     std::numeric_limits<float>::infinity(), -0.0f,
                                     std::numeric_limits<float>::max()};
                v = sp[(k / 97) % 4];
            }
            std::memcpy(p, &v, 4);
            break;
        }
        case STM_DTYPE_FLOAT64: {
            double v = smooth * 1.000001;
            if (special) {
                const double sp[4] = {-std::numeric_limits<double>::infinity(),
                                      std::numeric_limits<double>::quiet_NaN(), -0.0,
                                      std::numeric_limits<double>::denorm_min()};
                v = sp[(k / 97) % 4];
            }
            std::memcpy(p, &v, 8);
            break;
        }
        }
    }
    return out;
}

double as_double(stm_dtype d, const uint8_t *p)
{
    if (d == STM_DTYPE_FLOAT32) {
        float f;
        std::memcpy(&f, p, 4);
        return f;
    }
    double x;
    std::memcpy(&x, p, 8);
    return x;
}

// Encodes `a` with the arrays, pushing batches of `batch` frames (arrays first).
std::vector<uint8_t> encode_with_arrays(const Animation &a, const std::vector<ArraySpec> &specs,
                                        const Params &params, size_t batch,
                                        std::vector<stm_array_stats> *stats = nullptr,
                                        stm_status expect_finish = STM_OK)
{
    std::vector<uint8_t> out;
    stm_encoder *enc = nullptr;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    for (const auto &p : params)
        REQUIRE(stm_encoder_set_param(enc, p.first, p.second) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    for (size_t i = 0; i < specs.size(); i++) {
        uint32_t index = 99;
        const ArraySpec &s = specs[i];
        REQUIRE(stm_encoder_add_array(enc, s.name.c_str(), s.assoc, s.dtype, s.components,
                                      s.flags, &index) == STM_OK);
        REQUIRE(index == i);
        if (s.max_error > 0 || s.max_error_rel > 0)
            REQUIRE(stm_encoder_set_array_bound(enc, index, s.max_error, s.max_error_rel,
                                                s.reference_range) == STM_OK);
        if (s.rms_error > 0 || s.rms_error_rel > 0)
            REQUIRE(stm_encoder_set_array_target_rms(enc, index, s.rms_error, s.rms_error_rel,
                                                     s.rms_range) == STM_OK);
    }
    REQUIRE(stm_encoder_open_callback(enc, append_bytes, &out) == STM_OK);
    for (size_t i = 0; i < specs.size(); i++)
        if (specs[i].flags & STM_ARRAY_STATIC)
            REQUIRE(stm_encoder_push_array(enc, (uint32_t)i, specs[i].values.data(), 1) ==
                    STM_OK);
    for (uint64_t f = 0; f < a.num_frames; f += batch) {
        size_t n = (size_t)std::min<uint64_t>(batch, a.num_frames - f);
        for (size_t i = 0; i < specs.size(); i++) {
            const ArraySpec &s = specs[i];
            if (s.flags & STM_ARRAY_STATIC)
                continue;
            size_t frame_bytes = tuples_of(a, s) * s.components * stm_dtype_size(s.dtype);
            REQUIRE(stm_encoder_push_array(enc, (uint32_t)i, s.values.data() + f * frame_bytes,
                                           n) == STM_OK);
        }
        INFO(stm_encoder_error_detail(enc));
        REQUIRE(stm_encoder_push_frames(enc, a.frame(f), n, nullptr) == STM_OK);
    }
    INFO(stm_encoder_error_detail(enc));
    REQUIRE(stm_encoder_finish(enc) == expect_finish);
    if (stats) {
        stats->resize(specs.size());
        for (size_t i = 0; i < specs.size(); i++)
            REQUIRE(stm_encoder_array_stats(enc, (uint32_t)i, &(*stats)[i]) == STM_OK);
    }
    stm_encoder_free(enc);
    return out;
}

// Checks every array of the stream against its spec: exact ones bit for bit, bounded
// ones within their bound (finite values; the others bit for bit).
void check_arrays(const Animation &a, const std::vector<ArraySpec> &specs,
                  const std::vector<uint8_t> &bytes, uint64_t frames)
{
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_num_frames(dec) == frames);
    REQUIRE(stm_decoder_num_arrays(dec) == specs.size());
    for (size_t i = 0; i < specs.size(); i++) {
        const ArraySpec &s = specs[i];
        stm_array_info info;
        REQUIRE(stm_decoder_array_info(dec, (uint32_t)i, &info) == STM_OK);
        REQUIRE(std::string(info.name) == s.name);
        REQUIRE(info.association == s.assoc);
        REQUIRE(info.dtype == s.dtype);
        REQUIRE(info.components == s.components);
        REQUIRE(info.flags == s.flags);
        REQUIRE(info.num_tuples == tuples_of(a, s));
        uint32_t found = 99;
        REQUIRE(stm_decoder_find_array(dec, s.name.c_str(), s.assoc, &found) == STM_OK);
        REQUIRE(found == i);
        size_t es = stm_dtype_size(s.dtype), frame_bytes = tuples_of(a, s) * s.components * es;
        std::vector<uint8_t> got(frame_bytes * frames);
        INFO("array " << s.name);
        REQUIRE(stm_decoder_read_array(dec, (uint32_t)i, 0, frames, got.data()) == STM_OK);
        stm_array_stats st;
        REQUIRE(stm_decoder_array_stats(dec, (uint32_t)i, &st) == STM_OK);
        double bound = st.bound, worst = 0;
        for (uint64_t f = 0; f < frames; f++) {
            const uint8_t *want = s.values.data() + ((s.flags & STM_ARRAY_STATIC) ? 0 : f * frame_bytes);
            const uint8_t *have = got.data() + f * frame_bytes;
            if (bound == 0) {
                REQUIRE(std::memcmp(want, have, frame_bytes) == 0);
                continue;
            }
            for (size_t k = 0; k < frame_bytes / es; k++) {
                double x = as_double(s.dtype, want + k * es), y = as_double(s.dtype, have + k * es);
                if (std::isfinite(x)) {
                    REQUIRE(std::fabs(y - x) <= bound);
                    worst = std::max(worst, std::fabs(y - x));
                } else {
                    REQUIRE(std::memcmp(want + k * es, have + k * es, es) == 0);
                }
            }
        }
        if (bound > 0) {
            REQUIRE(st.max_error == worst);  // the encoder measured what a reader gets
            REQUIRE(st.missed == 0);
        }
    }
    stm_decoder_free(dec);
}

Animation wave_with_quads(uint64_t frames)
{
    return make_wave(9, 7, frames);
}

}  // namespace

TEST_CASE("arrays of every dtype round trip: exact bit for bit, bounded within the bound",
          "[arrays]")
{
    Animation a = wave_with_quads(23);
    const stm_dtype dtypes[] = {STM_DTYPE_INT8,   STM_DTYPE_UINT8,  STM_DTYPE_INT16,
                                STM_DTYPE_UINT16, STM_DTYPE_INT32,  STM_DTYPE_UINT32,
                                STM_DTYPE_INT64,  STM_DTYPE_UINT64, STM_DTYPE_FLOAT32,
                                STM_DTYPE_FLOAT64};
    std::vector<ArraySpec> specs;
    uint32_t seed = 1;
    for (stm_dtype d : dtypes)
        for (int cell = 0; cell < 2; cell++)
            for (int stat = 0; stat < 2; stat++) {
                ArraySpec s;
                s.name = std::string(stm_dtype_name(d)) + (cell ? "_cell" : "_point") +
                         (stat ? "_static" : "");
                s.assoc = cell ? STM_CELL_DATA : STM_POINT_DATA;
                s.dtype = d;
                s.components = 1 + (seed % 4) * 2;  // 1, 3, 5, 7
                s.flags = stat ? STM_ARRAY_STATIC : 0;
                s.values = make_values(d, stat ? 1 : a.num_frames, tuples_of(a, s),
                                       s.components, seed++, true);
                specs.push_back(s);
            }
    // Bounded floats: absolute, relative to a declared range, relative to the first batch.
    for (stm_dtype d : {STM_DTYPE_FLOAT32, STM_DTYPE_FLOAT64}) {
        ArraySpec s;
        s.assoc = STM_POINT_DATA;
        s.dtype = d;
        s.components = 3;
        s.flags = 0;
        s.values = make_values(d, a.num_frames, a.num_vertices, 3, seed++, true);
        s.name = std::string("bounded_abs_") + stm_dtype_name(d);
        s.max_error = 0.01;
        specs.push_back(s);
        s.name = std::string("bounded_rel_") + stm_dtype_name(d);
        s.max_error = 0;
        s.max_error_rel = 1e-4;
        s.reference_range = 300;
        specs.push_back(s);
        s.name = std::string("bounded_first_") + stm_dtype_name(d);
        s.reference_range = 0;
        s.flags = STM_ARRAY_STATIC;
        s.values.resize(a.num_vertices * 3 * stm_dtype_size(d));
        specs.push_back(s);
    }
    std::vector<stm_array_stats> enc_stats;
    for (size_t batch : {size_t(1), size_t(5), size_t(23)}) {
        auto bytes = encode_with_arrays(a, specs, {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 10}},
                                        batch, &enc_stats);
        check_arrays(a, specs, bytes, a.num_frames);
    }
    // The bounded arrays are smaller than exact storage, and say what they met.
    for (size_t i = 0; i < specs.size(); i++) {
        const ArraySpec &s = specs[i];
        INFO(s.name);
        if (s.max_error > 0)
            REQUIRE(enc_stats[i].bound == s.max_error);
        if (s.max_error_rel > 0 && s.reference_range > 0)
            REQUIRE(enc_stats[i].bound == s.max_error_rel * s.reference_range);
        if (s.max_error > 0 || s.max_error_rel > 0) {
            REQUIRE(enc_stats[i].bound > 0);
            REQUIRE(enc_stats[i].max_error <= enc_stats[i].bound);
            REQUIRE(enc_stats[i].exact_values > 0);  // the NaN, infinities and extremes
            REQUIRE(enc_stats[i].bytes < s.values.size() / 2);
        } else {
            REQUIRE(enc_stats[i].bound == 0);
            REQUIRE(enc_stats[i].max_error == 0);
        }
    }
}

TEST_CASE("a file without arrays declared has the bytes of a plain encode and arrays keep its format version",
          "[arrays]")
{
    Animation a = wave_with_quads(6);
    const Params traj = {{STM_PARAM_CODEC, 3}, {STM_PARAM_MODE, 2}};
    auto plain = encode(a, traj);
    auto again = encode_with_arrays(a, {}, traj, 7);
    REQUIRE(plain == again);
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, plain.data(), plain.size()) == STM_OK);
    // Codec 3: format 1.8 (0.12.0, its entropy model 1), with or without arrays
    // (1.3's arrays are allowed in every later version).
    REQUIRE(stm_decoder_format_version(dec) == 256u + 8);
    REQUIRE(stm_decoder_num_arrays(dec) == 0);
    ArraySpec s{"t", STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 0};
    s.values = make_values(STM_DTYPE_FLOAT32, a.num_frames, a.num_vertices, 1, 3, false);
    auto with = encode_with_arrays(a, {s}, traj, 7);
    REQUIRE(stm_decoder_open_memory(dec, with.data(), with.size()) == STM_OK);
    REQUIRE(stm_decoder_format_version(dec) == 256u + 8);
    // The positions are those of the file without arrays.
    std::vector<float> p(3 * a.num_vertices * a.num_frames);
    REQUIRE(stm_decoder_read_frames(dec, 0, a.num_frames, p.data()) == STM_OK);
    REQUIRE(p == decode_all(plain));
    stm_decoder_free(dec);
}

TEST_CASE("a file with a bounded float array is format 1.8 and reads back within its bound",
          "[arrays][model1]")
{
    // Its blocks may use residual model 1 (format 1.8, issue 15): the header, written
    // before any block, says 1.8 for every file with a float array declared with a
    // bound or an RMS target, whatever the blocks choose.  The paper's codec, whose
    // files are otherwise 1.6 (codec 3's are 1.8 anyway).
    Animation a = wave_with_quads(20);
    const Params traj = {{STM_PARAM_CODEC, STM_CODEC_PAPER}};
    for (int kind = 0; kind < 3; kind++) {
        ArraySpec s{"t", STM_POINT_DATA, STM_DTYPE_FLOAT32, 3, 0};
        if (kind == 0)
            s.max_error_rel = 1e-3;
        else if (kind == 1)
            s.max_error = 0.05;
        else
            s.rms_error_rel = 1e-3;
        s.values = make_values(STM_DTYPE_FLOAT32, a.num_frames, a.num_vertices, 3, 21, kind == 1);
        auto bytes = encode_with_arrays(a, {s}, traj, 7);
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        REQUIRE(stm_decoder_format_version(dec) == 256u + 8);
        stm_decoder_free(dec);
        check_arrays(a, {s}, bytes, a.num_frames);
        // Under a 1.7 header (no 1.7 writer wrote model 1) the positions still read
        // and the array's model 1 blocks are corrupt, with a detail naming the model.
        std::vector<uint8_t> old(bytes);
        stmtest::set_format_minor(old, 7);
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, old.data(), old.size()) == STM_OK);
        std::vector<float> frame(3 * (size_t)a.num_vertices);
        REQUIRE(stm_decoder_read_frames(dec, 0, 1, frame.data()) == STM_OK);
        std::vector<float> values(3 * (size_t)a.num_vertices);
        bool refused = false;
        for (uint64_t f = 0; f < a.num_frames && !refused; f++) {
            const stm_status st = stm_decoder_read_array(dec, 0, f, 1, values.data());
            if (st != STM_OK) {
                REQUIRE(st == STM_ERROR_CORRUPT);
                INFO(stm_decoder_error_detail(dec));
                CHECK(std::string(stm_decoder_error_detail(dec)).find("model") !=
                      std::string::npos);
                refused = true;
            }
        }
        CHECK(refused); // the smooth wave's blocks take model 1
        stm_decoder_free(dec);
    }
}

TEST_CASE("arrays read in any order equal the sequential read", "[arrays]")
{
    Animation a = wave_with_quads(37);
    ArraySpec s{"v", STM_POINT_DATA, STM_DTYPE_FLOAT64, 3, 0};
    s.values = make_values(STM_DTYPE_FLOAT64, a.num_frames, a.num_vertices, 3, 11, false);
    ArraySpec c{"id", STM_CELL_DATA, STM_DTYPE_INT32, 1, 0};
    c.values = make_values(STM_DTYPE_INT32, a.num_frames, a.cell_types.size(), 1, 12, false);
    // Segments of 8 frames, and one of 37 (three chunks of the array codec).
    const uint32_t block = GENERATE(8u, 37u);
    auto bytes = encode_with_arrays(a, {s, c},
                                    {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, block}}, 4);
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_num_segments(dec) == (block == 8 ? 5u : 1u));
    size_t fb = a.num_vertices * 3 * 8, cb = a.cell_types.size() * 4;
    std::mt19937 rng(5);
    for (int k = 0; k < 200; k++) {
        uint64_t f = rng() % a.num_frames, n = 1 + rng() % std::min<uint64_t>(5, a.num_frames - f);
        std::vector<uint8_t> got(fb * n), gotc(cb * n);
        REQUIRE(stm_decoder_read_array(dec, k % 2, f, n, k % 2 ? gotc.data() : got.data()) == STM_OK);
        if (k % 2)
            REQUIRE(std::memcmp(gotc.data(), c.values.data() + f * cb, cb * n) == 0);
        else
            REQUIRE(std::memcmp(got.data(), s.values.data() + f * fb, fb * n) == 0);
        // Interleaved with positions.
        std::vector<float> xyz(3 * a.num_vertices);
        REQUIRE(stm_decoder_read_frame(dec, f, xyz.data()) == STM_OK);
    }
    std::vector<uint8_t> one(fb);
    REQUIRE(stm_decoder_read_array(dec, 0, a.num_frames, 1, one.data()) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_decoder_read_array(dec, 2, 0, 1, one.data()) == STM_ERROR_INVALID_ARGUMENT);
    uint32_t idx;
    REQUIRE(stm_decoder_find_array(dec, "v", STM_CELL_DATA, &idx) == STM_ERROR_INVALID_ARGUMENT);
    stm_decoder_free(dec);
}

TEST_CASE("the array API refuses what it cannot store, naming the array", "[arrays][api]")
{
    Animation a = wave_with_quads(4);
    stm_encoder *enc = nullptr;
    std::vector<uint8_t> out;
    uint32_t idx;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_add_array(enc, "x", STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 0, &idx) ==
            STM_ERROR_BAD_STATE);  // before the mesh
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    REQUIRE(stm_encoder_add_array(enc, "", STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 0, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_add_array(enc, nullptr, STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 0, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_add_array(enc, std::string(256, 'a').c_str(), STM_POINT_DATA,
                                  STM_DTYPE_FLOAT32, 1, 0, &idx) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_add_array(enc, "x", STM_POINT_DATA, (stm_dtype)11, 1, 0, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_add_array(enc, "x", STM_POINT_DATA, STM_DTYPE_FLOAT32, 0, 0, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_add_array(enc, "x", STM_POINT_DATA, STM_DTYPE_FLOAT32, 10, 0, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_add_array(enc, "x", STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 4, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_add_array(enc, "x", (stm_association)2, STM_DTYPE_FLOAT32, 1, 0, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_add_array(enc, "velocity", STM_POINT_DATA, STM_DTYPE_FLOAT32, 3, 0, &idx) ==
            STM_OK);
    REQUIRE(idx == 0);
    REQUIRE(stm_encoder_add_array(enc, "velocity", STM_POINT_DATA, STM_DTYPE_FLOAT64, 3, 0, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("velocity") != std::string::npos);
    // The same name as cell data is another array.
    REQUIRE(stm_encoder_add_array(enc, "velocity", STM_CELL_DATA, STM_DTYPE_INT16, 1, 0, &idx) ==
            STM_OK);
    REQUIRE(stm_encoder_add_array(enc, "material", STM_CELL_DATA, STM_DTYPE_UINT8, 1,
                                  STM_ARRAY_STATIC, &idx) == STM_OK);
    REQUIRE(stm_encoder_set_array_bound(enc, 1, 0.1, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("integer") != std::string::npos);
    REQUIRE(stm_encoder_set_array_bound(enc, 0, -1, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_array_bound(enc, 0, NAN, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_array_bound(enc, 7, 0.1, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_array_bound(enc, 0, 0.1, 0, 0) == STM_OK);
    REQUIRE(stm_encoder_push_array(enc, 0, a.xyz.data(), 1) == STM_ERROR_BAD_STATE);  // not open
    REQUIRE(stm_encoder_open_callback(enc, append_bytes, &out) == STM_OK);
    REQUIRE(stm_encoder_add_array(enc, "late", STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 0, &idx) ==
            STM_ERROR_BAD_STATE);
    // Positions before the arrays: refused, nothing kept, the encoder usable.
    REQUIRE(stm_encoder_push_frames(enc, a.frame(0), 1, nullptr) == STM_ERROR_BAD_STATE);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("\"velocity\" holds 0 frames") !=
            std::string::npos);
    REQUIRE(stm_encoder_frames_pushed(enc) == 0);
    std::vector<uint8_t> mat(a.cell_types.size(), 3);
    std::vector<int16_t> cv(a.cell_types.size() * 2, 7);
    REQUIRE(stm_encoder_push_array(enc, 0, a.xyz.data(), 2) == STM_OK);
    REQUIRE(stm_encoder_push_array(enc, 1, cv.data(), 2) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, a.frame(0), 1, nullptr) == STM_ERROR_BAD_STATE);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("static array \"material\"") !=
            std::string::npos);
    REQUIRE(stm_encoder_push_array(enc, 2, mat.data(), 2) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_push_array(enc, 2, nullptr, 1) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_push_array(enc, 2, mat.data(), 1) == STM_OK);
    REQUIRE(stm_encoder_push_array(enc, 2, mat.data(), 1) == STM_ERROR_BAD_STATE);
    REQUIRE(stm_encoder_push_array(enc, 3, mat.data(), 1) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_push_frames(enc, a.frame(0), 1, nullptr) == STM_OK);
    // Frames of arrays ahead of the positions at finish: refused, not dropped.
    REQUIRE(stm_encoder_finish(enc) == STM_ERROR_BAD_STATE);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("holds 2 frames") != std::string::npos);
    REQUIRE(stm_encoder_push_frames(enc, a.frame(1), 1, nullptr) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    stm_encoder_free(enc);
    REQUIRE(stm_dtype_size(STM_DTYPE_UINT16) == 2);
    REQUIRE(stm_dtype_size((stm_dtype)0) == 0);
    REQUIRE(std::string(stm_dtype_name(STM_DTYPE_FLOAT64)) == "float64");
    REQUIRE(stm_dtype_name((stm_dtype)11) == nullptr);
    // Cell data on a point cloud.
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, 5, 0, nullptr, nullptr, nullptr) == STM_OK);
    REQUIRE(stm_encoder_add_array(enc, "c", STM_CELL_DATA, STM_DTYPE_FLOAT32, 1, 0, &idx) ==
            STM_ERROR_INVALID_ARGUMENT);
    stm_encoder_free(enc);
}

TEST_CASE("a stream with arrays cut short keeps the segments whose arrays are whole",
          "[arrays][robustness]")
{
    Animation a = wave_with_quads(12);
    ArraySpec s{"u", STM_POINT_DATA, STM_DTYPE_FLOAT32, 3, 0};
    s.values = make_values(STM_DTYPE_FLOAT32, a.num_frames, a.num_vertices, 3, 21, false);
    ArraySpec m{"m", STM_CELL_DATA, STM_DTYPE_UINT16, 1, STM_ARRAY_STATIC};
    m.values = make_values(STM_DTYPE_UINT16, 1, a.cell_types.size(), 1, 22, false);
    auto bytes = encode_with_arrays(a, {m, s}, {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 4}}, 3);
    size_t fb = a.num_vertices * 3 * 4;
    uint64_t last_frames = 0;
    for (size_t cut = 0; cut < bytes.size(); cut += 7) {
        std::vector<uint8_t> part(bytes.begin(), bytes.begin() + cut);
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        stm_status st = stm_decoder_open_memory(dec, part.data(), part.size());
        if (st == STM_OK) {
            uint64_t n = stm_decoder_num_frames(dec);
            REQUIRE(n >= last_frames);
            last_frames = n;
            if (n) {
                std::vector<uint8_t> got(fb * n);
                INFO("cut at " << cut);
                REQUIRE(stm_decoder_read_array(dec, 1, 0, n, got.data()) == STM_OK);
                REQUIRE(std::memcmp(got.data(), s.values.data(), fb * n) == 0);
                std::vector<uint8_t> mm(m.values.size());
                REQUIRE(stm_decoder_read_array(dec, 0, n - 1, 1, mm.data()) == STM_OK);
                REQUIRE(mm == m.values);
            }
        } else {
            REQUIRE((st == STM_ERROR_TRUNCATED || st == STM_ERROR_CORRUPT));
        }
        stm_decoder_free(dec);
    }
    REQUIRE(last_frames == 12);
    // Cut inside the last segment's AVAR chunk: its SEGM is whole, but it is not kept.
    size_t avar = 0;
    for (size_t k = 0; k + 4 <= bytes.size(); k++)
        if (std::memcmp(bytes.data() + k, "AVAR", 4) == 0)
            avar = k;
    REQUIRE(avar > 0);
    uint64_t avar_size;
    std::memcpy(&avar_size, bytes.data() + avar + 8, 8);
    for (size_t cut : {avar, avar + 24, avar + 24 + (size_t)avar_size - 1,
                       avar + 24 + (size_t)avar_size}) {
        std::vector<uint8_t> part(bytes.begin(), bytes.begin() + cut);
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, part.data(), part.size()) == STM_OK);
        REQUIRE(stm_decoder_is_truncated(dec) == 1);
        REQUIRE(stm_decoder_num_frames(dec) == (cut == avar + 24 + avar_size ? 12u : 8u));
        stm_decoder_free(dec);
    }
}

TEST_CASE("a damaged stream with arrays is reported or harmless", "[arrays][robustness]")
{
    Animation a = wave_with_quads(6);
    ArraySpec s{"u", STM_POINT_DATA, STM_DTYPE_FLOAT64, 2, 0, 0.001};
    s.values = make_values(STM_DTYPE_FLOAT64, a.num_frames, a.num_vertices, 2, 31, true);
    ArraySpec m{"m", STM_CELL_DATA, STM_DTYPE_INT8, 1, STM_ARRAY_STATIC};
    m.values = make_values(STM_DTYPE_INT8, 1, a.cell_types.size(), 1, 32, false);
    auto bytes = encode_with_arrays(a, {m, s}, {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 3}}, 6);
    std::vector<uint8_t> ref_u(a.num_vertices * 2 * 8 * a.num_frames), ref_m(m.values.size());
    {
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
        REQUIRE(stm_decoder_read_array(dec, 1, 0, a.num_frames, ref_u.data()) == STM_OK);
        REQUIRE(stm_decoder_read_array(dec, 0, 0, 1, ref_m.data()) == STM_OK);
        stm_decoder_free(dec);
    }
    for (size_t k = 0; k < bytes.size(); k++) {
        std::vector<uint8_t> bad = bytes;
        bad[k] ^= 0x5A;
        stm_decoder *dec = nullptr;
        REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
        stm_status st = stm_decoder_open_memory(dec, bad.data(), bad.size());
        if (st == STM_OK && stm_decoder_num_arrays(dec) == 2 &&
            stm_decoder_num_frames(dec) == a.num_frames) {
            std::vector<uint8_t> u(ref_u.size()), mm(ref_m.size());
            stm_status su = stm_decoder_read_array(dec, 1, 0, a.num_frames, u.data());
            stm_status sm = stm_decoder_read_array(dec, 0, 0, 1, mm.data());
            INFO("byte " << k);
            REQUIRE((su == STM_OK || su == STM_ERROR_CORRUPT));
            REQUIRE((sm == STM_OK || sm == STM_ERROR_CORRUPT));
            if (su == STM_OK)
                REQUIRE(u == ref_u);
            if (sm == STM_OK)
                REQUIRE(mm == ref_m);
            if (su != STM_OK || sm != STM_OK)
                REQUIRE(std::string(stm_decoder_error_detail(dec)).size() > 0);
        } else if (st != STM_OK) {
            REQUIRE((st == STM_ERROR_CORRUPT || st == STM_ERROR_TRUNCATED ||
                     st == STM_ERROR_UNSUPPORTED));
        }
        stm_decoder_free(dec);
    }
}

// ---- the block codec's modes, through its internal interface ----

extern "C" {
#include "fields/array_codec.h"
#include "mesh.h"
}

namespace {

struct Block {
    std::vector<uint8_t> bytes;
    stm__array_figures fig{};
};

Block code_block(const stm__array_shape &shape, const void *values, double bound)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__buf out;
    stm__buf_init(&out, &mem);
    char detail[256] = "";
    Block b;
    INFO(detail);
    REQUIRE(stm__array_encode(&mem, &shape, values, bound, &out, &b.fig, detail) == STM_OK);
    b.bytes.assign(out.data, out.data + out.size);
    stm__buf_free(&out);
    return b;
}

std::vector<uint8_t> decode_block(const stm__array_shape &shape, const Block &b)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__array_cursor cur;
    char detail[256] = "";
    size_t frame = (size_t)shape.num_tuples * shape.components * stm_dtype_size(shape.dtype);
    std::vector<uint8_t> out(frame * shape.num_frames);
    REQUIRE(stm__array_cursor_start(&cur, &mem, &shape, b.bytes.data(), b.bytes.size(), detail) ==
            STM_OK);
    for (uint32_t f = 0; f < shape.num_frames; f++)
        REQUIRE(stm__array_cursor_next(&cur, out.data() + f * frame, detail) == STM_OK);
    REQUIRE(stm__array_cursor_next(&cur, out.data(), detail) == STM_ERROR_CORRUPT);
    stm__array_cursor_free(&cur);
    return out;
}

}  // namespace

TEST_CASE("a block larger than the encoder's symbol window round-trips, escapes included",
          "[arrays]")
{
    // The encoder keeps the grid symbols of the frames its predictor choice looks at,
    // at most 4M values (array_codec.c, ESTIMATE_VALUES); later frames are computed one
    // at a time into two frames of spill.  2 x 1M values per frame, 3 frames: frame 2
    // takes the spill path.  A NaN, an infinity and a huge value in every frame are
    // escapes, marked in the cached and the spilled symbols alike.
    const uint32_t n = 1000000, c = 2, frames = 3;
    const size_t row = (size_t)n * c;
    std::vector<double> v(row * frames);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> noise(-1e-3, 1e-3);
    for (uint32_t f = 0; f < frames; f++)
        for (size_t k = 0; k < row; k++)
            v[f * row + k] = std::sin(1e-4 * (double)k + 0.3 * f) + noise(rng);
    for (uint32_t f = 0; f < frames; f++) {
        v[f * row + 17] = std::numeric_limits<double>::quiet_NaN();
        v[f * row + 1000001] = -std::numeric_limits<double>::infinity();
        v[f * row + row - 3] = 1e300;
    }
    stm__array_shape shape{STM_DTYPE_FLOAT64, c, n, frames, nullptr};
    for (double bound : {1e-3, 0.0}) {
        INFO("bound " << bound);
        Block b = code_block(shape, v.data(), bound);
        CHECK(b.fig.mismatch == 0);
        CHECK(b.fig.max_error <= bound);
        std::vector<uint8_t> raw = decode_block(shape, b);
        const double *got = reinterpret_cast<const double *>(raw.data());
        size_t misses = 0, exact = 0;
        for (size_t k = 0; k < v.size(); k++) {
            if (!std::isfinite(v[k]) || std::fabs(v[k]) > 1e200 || bound == 0) {
                exact += std::memcmp(&got[k], &v[k], sizeof(double)) == 0;
                continue;
            }
            misses += !(std::fabs(got[k] - v[k]) <= bound);
        }
        CHECK(misses == 0);
        CHECK(exact == (bound == 0 ? v.size() : (size_t)3 * frames));
    }
}

TEST_CASE("the array codec predicts along the mesh, deflates repeated bytes, and decodes "
          "what it coded",
          "[arrays]")
{
    // A 30 x 20 quad grid whose vertex ids are shuffled: a field linear in the grid
    // coordinates is smooth on the mesh and noise in id order.
    const uint32_t nx = 30, ny = 20, n = nx * ny;
    std::vector<uint32_t> id(n);
    for (uint32_t i = 0; i < n; i++)
        id[i] = i;
    std::mt19937 rng(7);
    std::shuffle(id.begin(), id.end(), rng);
    std::vector<uint8_t> types;
    std::vector<uint32_t> offsets{0}, points;
    for (uint32_t y = 0; y + 1 < ny; y++)
        for (uint32_t x = 0; x + 1 < nx; x++) {
            uint32_t q[4] = {id[y * nx + x], id[y * nx + x + 1], id[(y + 1) * nx + x + 1],
                             id[(y + 1) * nx + x]};
            points.insert(points.end(), q, q + 4);
            offsets.push_back((uint32_t)points.size());
            types.push_back(STM_CELL_QUAD);
        }
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__graph graph{};
    REQUIRE(stm__graph_build(&mem, &graph, n, types.size(), types.data(), offsets.data(),
                             points.data()) == STM_OK);
    stm__cells cells{n, types.size(), types.data(), offsets.data(), points.data()};
    stm__array_mesh mesh{};
    REQUIRE(stm__array_mesh_build(&mem, &graph, &cells, &mesh) == STM_OK);
    const uint32_t frames = 5;
    std::vector<double> linear(frames * n * 2);
    for (uint32_t f = 0; f < frames; f++)
        for (uint32_t y = 0; y < ny; y++)
            for (uint32_t x = 0; x < nx; x++)
                for (uint32_t c = 0; c < 2; c++)
                    linear[(f * n + id[y * nx + x]) * 2 + c] =
                        0.37 * x - 1.1 * y + 0.01 * f + 5.0 * c + 1e-3 * std::sin(x * y + f);
    stm__array_shape with{STM_DTYPE_FLOAT64, 2, n, frames, &mesh};
    stm__array_shape without{STM_DTYPE_FLOAT64, 2, n, frames, nullptr};
    for (double bound : {1e-3, 1e-6}) {
        Block a = code_block(with, linear.data(), bound);
        Block b = code_block(without, linear.data(), bound);
        INFO("bound " << bound << ": " << a.bytes.size() << " bytes on the mesh, "
                      << b.bytes.size() << " in id order");
        REQUIRE(stm__array_block_uses_mesh(a.bytes.data(), a.bytes.size()) == 1);
        REQUIRE(stm__array_block_uses_mesh(b.bytes.data(), b.bytes.size()) == 0);
        // At 1e-6 the sine term (1e-3) is what costs, along the mesh or not.
        REQUIRE(a.bytes.size() * (bound > 1e-4 ? 2 : 1) < b.bytes.size());
        for (const Block *blk : {&a, &b}) {
            auto got = decode_block(blk == &a ? with : without, *blk);
            const double *y = reinterpret_cast<const double *>(got.data());
            double worst = 0;
            for (size_t k = 0; k < linear.size(); k++)
                worst = std::max(worst, std::fabs(y[k] - linear[k]));
            REQUIRE(worst <= bound);
            REQUIRE(worst == blk->fig.max_error);
            REQUIRE(blk->fig.mismatch == 0);
        }
        // A mesh-coded block needs the mesh: without it, it is corrupt.
        stm__array_cursor cur;
        char detail[256];
        REQUIRE(stm__array_cursor_start(&cur, &mem, &without, a.bytes.data(), a.bytes.size(),
                                        detail) == STM_ERROR_CORRUPT);
        stm__array_cursor_free(&cur);
    }
    // Exact storage along the mesh, bit for bit.
    Block e = code_block(with, linear.data(), 0);
    REQUIRE(decode_block(with, e) ==
            std::vector<uint8_t>((const uint8_t *)linear.data(),
                                 (const uint8_t *)(linear.data() + linear.size())));
    // Values that repeat a few patterns: deflated (mode 2), exact.
    std::vector<double> repeated(frames * n * 2);
    const double pattern[5] = {26.9071, -0.223566, 11.2829, 1e-5, 3.0};
    for (size_t k = 0; k < repeated.size(); k++)
        repeated[k] = pattern[(k * 7 + k / 3) % 5];
    Block d = code_block(without, repeated.data(), 0);
    REQUIRE(d.bytes[1] == 2);
    REQUIRE(decode_block(without, d) ==
            std::vector<uint8_t>((const uint8_t *)repeated.data(),
                                 (const uint8_t *)(repeated.data() + repeated.size())));
    // Cut short or damaged: corrupt, never beyond the block.
    for (const Block *blk : {&e, &d}) {
        for (size_t cut : {size_t(0), size_t(15), blk->bytes.size() / 2}) {
            stm__array_cursor cur;
            char detail[256];
            const stm__array_shape &shape = blk == &e ? with : without;
            stm_status st = stm__array_cursor_start(&cur, &mem, &shape, blk->bytes.data(), cut,
                                                    detail);
            std::vector<uint8_t> frame(n * 2 * 8);
            for (uint32_t f = 0; st == STM_OK && f < frames; f++)
                st = stm__array_cursor_next(&cur, frame.data(), detail);
            REQUIRE(st == STM_ERROR_CORRUPT);
            stm__array_cursor_free(&cur);
        }
    }
    stm__array_mesh_free(&mem, &mesh);
    stm__graph_free(&mem, &graph);
}

// ---- the golden file of format 1.3 ----

extern "C" {
#include "golden_source.h"
}

TEST_CASE("good-wave-arrays.stm (format 1.3) and good-wave-arrays-model1.stm (1.8) decode "
          "their arrays as they were made",
          "[arrays][golden]")
{
  // The same wave and arrays, written by library 0.5.0 (1.3) and with residual model 1
  // (1.8, issue 15: the bounded temperature's blocks use it where it is smaller).
  for (unsigned minor : {3u, 8u}) {
    INFO("format 1." << minor);
    auto bytes = read_file(std::string(STM_TEST_DATA_DIR) +
                           (minor == 3 ? "/good-wave-arrays.stm" : "/good-wave-arrays-model1.stm"));
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_format_version(dec) == 256u + minor);
    REQUIRE(stm_decoder_num_arrays(dec) == 4);
    const uint32_t nx = 6, ny = 5, V = nx * ny, F = 30;
    const size_t T = golden_wave_triangles(nx, ny, nullptr);
    uint32_t it, iv, ifl, im;
    REQUIRE(stm_decoder_find_array(dec, "temperature", STM_POINT_DATA, &it) == STM_OK);
    REQUIRE(stm_decoder_find_array(dec, "velocity", STM_POINT_DATA, &iv) == STM_OK);
    REQUIRE(stm_decoder_find_array(dec, "flag", STM_POINT_DATA, &ifl) == STM_OK);
    REQUIRE(stm_decoder_find_array(dec, "material", STM_CELL_DATA, &im) == STM_OK);
    std::vector<double> temp(V);
    std::vector<float> vel(3 * V);
    std::vector<uint8_t> flag(V);
    std::vector<int32_t> mat(T);
    for (uint32_t f = 0; f < F; f++) {
        REQUIRE(stm_decoder_read_array(dec, it, f, 1, temp.data()) == STM_OK);
        REQUIRE(stm_decoder_read_array(dec, iv, f, 1, vel.data()) == STM_OK);
        REQUIRE(stm_decoder_read_array(dec, ifl, f, 1, flag.data()) == STM_OK);
        REQUIRE(stm_decoder_read_array(dec, im, f, 1, mat.data()) == STM_OK);
        for (uint32_t v = 0; v < V; v++) {
            REQUIRE(std::fabs(temp[v] - golden_temperature(nx, ny, f, v)) <=
                    GOLDEN_TEMPERATURE_BOUND);
            REQUIRE(flag[v] == golden_flag(f, v));
            for (uint32_t c = 0; c < 3; c++)
                REQUIRE(vel[3 * v + c] == golden_velocity(f, v, c));
        }
        for (size_t c = 0; c < T; c++)
            REQUIRE(mat[c] == golden_material((uint32_t)c));
    }
    stm_array_stats st;
    REQUIRE(stm_decoder_array_stats(dec, it, &st) == STM_OK);
    REQUIRE(st.bound == GOLDEN_TEMPERATURE_BOUND);
    REQUIRE(st.num_values == (uint64_t)V * F);
    stm_decoder_free(dec);
    if (minor != 3)
        continue;
    // Cut inside the third segment's arrays: two segments remain, with their arrays.
    bytes = read_file(std::string(STM_TEST_DATA_DIR) + "/good-wave-arrays-cut-in-arrays-3.stm");
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_num_frames(dec) == 16);
    REQUIRE(stm_decoder_read_array(dec, ifl, 15, 1, flag.data()) == STM_OK);
    for (uint32_t v = 0; v < V; v++)
        REQUIRE(flag[v] == golden_flag(15, v));
    stm_decoder_free(dec);
  }
}

TEST_CASE("a trilinear field on hexahedra is predicted by the solids", "[arrays]")
{
    // A 7 x 6 x 5 grid of hexahedra, vertex ids shuffled.
    const uint32_t nx = 8, ny = 7, nz = 6, n = nx * ny * nz;
    std::vector<uint32_t> id(n);
    for (uint32_t i = 0; i < n; i++)
        id[i] = i;
    std::mt19937 rng(9);
    std::shuffle(id.begin(), id.end(), rng);
    auto at = [&](uint32_t x, uint32_t y, uint32_t z) { return id[(z * ny + y) * nx + x]; };
    std::vector<uint8_t> types;
    std::vector<uint32_t> offsets{0}, points;
    for (uint32_t z = 0; z + 1 < nz; z++)
        for (uint32_t y = 0; y + 1 < ny; y++)
            for (uint32_t x = 0; x + 1 < nx; x++) {
                uint32_t h[8] = {at(x, y, z),         at(x + 1, y, z),     at(x + 1, y + 1, z),
                                 at(x, y + 1, z),     at(x, y, z + 1),     at(x + 1, y, z + 1),
                                 at(x + 1, y + 1, z + 1), at(x, y + 1, z + 1)};
                points.insert(points.end(), h, h + 8);
                offsets.push_back((uint32_t)points.size());
                types.push_back(STM_CELL_HEXAHEDRON);
            }
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__graph graph{};
    REQUIRE(stm__graph_build(&mem, &graph, n, types.size(), types.data(), offsets.data(),
                             points.data()) == STM_OK);
    stm__cells cells{n, types.size(), types.data(), offsets.data(), points.data()};
    stm__array_mesh mesh{};
    REQUIRE(stm__array_mesh_build(&mem, &graph, &cells, &mesh) == STM_OK);
    uint32_t with_solid = 0;
    for (uint32_t p = 0; p < n; p++)
        with_solid += mesh.solid[p] != UINT32_MAX;
    REQUIRE(with_solid == (nx - 1) * (ny - 1) * (nz - 1)); // every hexahedron predicts one
    // Exactly trilinear on the grid (integers: no rounding anywhere): stored exactly, the
    // solids' residuals are all zero, so it costs far less than the parallelograms' do.
    const uint32_t frames = 3;
    std::vector<int32_t> tri(frames * n);
    for (uint32_t f = 0; f < frames; f++)
        for (uint32_t z = 0; z < nz; z++)
            for (uint32_t y = 0; y < ny; y++)
                for (uint32_t x = 0; x < nx; x++)
                    tri[f * n + at(x, y, z)] =
                        (int32_t)(1000 * x * y * z + 37 * x * y - 11 * y * z + 5 * x + f * 7);
    stm__array_shape shape{STM_DTYPE_INT32, 1, n, frames, &mesh};
    Block b = code_block(shape, tri.data(), 0);
    INFO(b.bytes.size() << " bytes, predictor " << (int)b.bytes[0]);
    REQUIRE((b.bytes[0] == 6 || b.bytes[0] == 7));
    // The same without the solids (predictors 6 and 7 then fall back to 4 and 5).
    std::vector<uint32_t> kept(mesh.solid, mesh.solid + n);
    std::fill(mesh.solid, mesh.solid + n, UINT32_MAX);
    Block flat = code_block(shape, tri.data(), 0);
    std::copy(kept.begin(), kept.end(), mesh.solid);
    INFO("without solids " << flat.bytes.size() << " bytes");
    REQUIRE(b.bytes.size() < flat.bytes.size());  // 439 against 524 bytes when written
    REQUIRE(decode_block(shape, b) == std::vector<uint8_t>((const uint8_t *)tri.data(),
                                                           (const uint8_t *)(tri.data() + tri.size())));
    stm__array_mesh_free(&mem, &mesh);
    stm__graph_free(&mem, &graph);
}

namespace {

// The RMS error of the decoded array `index` over frames [first, first + count) (a
// static array: its one frame), computed here from the original values.
struct Errors {
    double rms = 0, max = 0;
};

Errors measure(stm_decoder *dec, uint32_t index, const ArraySpec &s, size_t tuples,
               uint64_t first, uint64_t count)
{
    size_t es = stm_dtype_size(s.dtype), row = tuples * s.components;
    bool stat = (s.flags & STM_ARRAY_STATIC) != 0;
    std::vector<uint8_t> got(row * es * count);
    REQUIRE(stm_decoder_read_array(dec, index, first, count, got.data()) == STM_OK);
    double sse = 0;
    Errors e;
    uint64_t frames = stat ? 1 : count;
    for (uint64_t f = 0; f < frames; f++)
        for (size_t k = 0; k < row; k++) {
            const uint8_t *want = s.values.data() + ((stat ? 0 : first + f) * row + k) * es;
            double x = as_double(s.dtype, want), y = as_double(s.dtype, got.data() + (f * row + k) * es);
            if (!std::isfinite(x)) {
                REQUIRE(std::memcmp(want, got.data() + (f * row + k) * es, es) == 0);
                continue;
            }
            double err = std::fabs(y - x);
            sse += err * err;
            e.max = std::max(e.max, err);
        }
    e.rms = std::sqrt(sse / (double)(frames * row));
    return e;
}

std::vector<uint8_t> float64_values(const std::vector<double> &v)
{
    std::vector<uint8_t> out(v.size() * 8);
    std::memcpy(out.data(), v.data(), out.size());
    return out;
}

}  // namespace

TEST_CASE("an RMS target holds on every segment, alone or with a bound", "[arrays]")
{
    Animation a = make_wave(30, 20, 23);  // 600 vertices, quads; segments of 10, 10, 3
    const size_t V = a.num_vertices, F = a.num_frames;
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<double> noise(F * V * 3), smooth(F * V), sparse(F * V), lumpy(V);
    for (size_t k = 0; k < noise.size(); k++)
        noise[k] = 50.0 * u(rng);  // range about 100
    for (size_t f = 0; f < F; f++)
        for (size_t i = 0; i < V; i++) {
            double x = (double)(i % 30), y = (double)(i / 30);
            smooth[f * V + i] = 10.0 * std::sin(0.2 * x + 0.05 * (double)f) * std::cos(0.15 * y);
            // A reaction force: zero but at a few supports.
            sparse[f * V + i] = i % 37 == 0 ? 1000.0 * std::sin(0.3 * (double)f + (double)i) : 0.0;
        }
    // Values on the half steps of the first grid tried (whose errors are then all as
    // large as its bound: RMS sqrt(3) times the target), which the search must tighten.
    const double T = 0.01, b0 = std::sqrt(3.0) * T, s0 = 2 * b0 * (1.0 - 1.0 / 1048576.0);
    for (size_t i = 0; i < V; i++)
        lumpy[i] = s0 * ((double)(i % 50) + 0.5);
    ArraySpec rnd{"noise", STM_POINT_DATA, STM_DTYPE_FLOAT64, 3, 0};
    rnd.values = float64_values(noise);
    rnd.rms_error_rel = 1e-3;  // of the first batch's range
    ArraySpec smo{"smooth", STM_POINT_DATA, STM_DTYPE_FLOAT64, 1, 0};
    smo.values = float64_values(smooth);
    smo.rms_error_rel = 1e-4;
    smo.rms_range = 20;
    ArraySpec spa{"sparse", STM_POINT_DATA, STM_DTYPE_FLOAT64, 1, 0};
    spa.values = float64_values(sparse);
    spa.rms_error = 0.5;
    ArraySpec tight = smo;  // a bound tighter than the target: the bound decides
    tight.name = "tight";
    tight.max_error = 1e-4;
    tight.rms_error_rel = 0;
    tight.rms_error = 1e-3;
    ArraySpec loose = rnd;  // a bound looser than the target: both hold
    loose.name = "loose";
    loose.max_error = 1.0;
    loose.rms_error_rel = 0;
    loose.rms_error = 0.2;
    ArraySpec lum{"lumpy", STM_POINT_DATA, STM_DTYPE_FLOAT64, 1, STM_ARRAY_STATIC};
    lum.values = float64_values(lumpy);
    lum.rms_error = T;
    ArraySpec f32{"float32", STM_CELL_DATA, STM_DTYPE_FLOAT32, 2, 0};
    f32.values = make_values(STM_DTYPE_FLOAT32, F, a.cell_types.size(), 2, 9, true);
    f32.rms_error = 0.05;
    std::vector<ArraySpec> specs = {rnd, smo, spa, tight, loose, lum, f32};

    std::vector<stm_array_stats> st;
    auto bytes = encode_with_arrays(a, specs, {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 10}},
                                    4, &st);
    std::vector<stm_array_stats> exact_st;
    std::vector<ArraySpec> exact = specs;
    for (auto &s : exact)
        s.rms_error = s.rms_error_rel = s.max_error = 0;
    encode_with_arrays(a, exact, {{STM_PARAM_MODE, 0}, {STM_PARAM_BLOCK_FRAMES, 10}}, 23,
                       &exact_st);

    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    REQUIRE(stm_decoder_num_segments(dec) == 3);
    double first_range = 0;
    {
        auto mm = std::minmax_element(noise.begin(), noise.begin() + 4 * V * 3);
        first_range = *mm.second - *mm.first;
    }
    const double targets[] = {1e-3 * first_range, 1e-4 * 20, 0.5, 1e-3, 0.2, T, 0.05};
    for (size_t i = 0; i < specs.size(); i++) {
        const ArraySpec &s = specs[i];
        const double target = targets[i];
        size_t tuples = tuples_of(a, s);
        INFO("array " << s.name << ", target " << target);
        stm_array_info info;
        REQUIRE(stm_decoder_array_info(dec, (uint32_t)i, &info) == STM_OK);
        // The file records the bound as declared only (the target is not stored).
        REQUIRE(info.max_error == s.max_error);
        REQUIRE(info.max_error_rel == 0);
        stm_array_stats ds;
        REQUIRE(stm_decoder_array_stats(dec, (uint32_t)i, &ds) == STM_OK);
        REQUIRE(ds.missed == 0);
        REQUIRE(st[i].missed == 0);
        REQUIRE(ds.bound == st[i].bound);
        REQUIRE(ds.bound > 0);
        // Every segment meets the target, measured here on the decoded values.
        double sse = 0, worst = 0;
        uint64_t n = 0;
        for (uint32_t g = 0; g < 3; g++) {
            uint64_t first;
            uint32_t count;
            REQUIRE(stm_decoder_segment_info(dec, g, &first, &count, nullptr, nullptr, nullptr,
                                             nullptr) == STM_OK);
            Errors e = measure(dec, (uint32_t)i, s, tuples, first, count);
            INFO("segment " << g << ": rms " << e.rms << ", max " << e.max);
            REQUIRE(e.rms <= target);
            REQUIRE(e.max <= ds.bound);
            if (s.max_error > 0)
                REQUIRE(e.max <= s.max_error);
            uint64_t values = (s.flags & STM_ARRAY_STATIC ? 1 : count) * tuples * s.components;
            sse += e.rms * e.rms * (double)values;
            worst = std::max(worst, e.max);
            n += values;
            if (s.flags & STM_ARRAY_STATIC)
                break;
        }
        double rms = std::sqrt(sse / (double)n);
        REQUIRE(rms <= target);
        REQUIRE(std::fabs(rms - st[i].rms_error) <= 1e-9 * target);  // what the encoder measured
        REQUIRE(worst == st[i].max_error);
        // Not finer than it needs: the RMS is near the target (the bound decides for
        // "tight"), and it costs less than exact storage.
        if (s.name == "tight")
            REQUIRE(st[i].bound == s.max_error);
        else if (s.name != "float32")  // its NaNs and extremes are stored exactly
            REQUIRE(rms >= 0.7 * target);
        REQUIRE(st[i].bytes < exact_st[i].bytes);
    }
    // The noise is coded on about the grid of sqrt(3) times the target; the sparse
    // field's zeros sit on every grid, so its bound grows far beyond that.
    REQUIRE(st[0].bound >= 1.5 * targets[0]);
    REQUIRE(st[2].bound > 4 * std::sqrt(3.0) * 0.5);
    // The lumpy values left an RMS of the first grid's bound: the search tightened.
    REQUIRE(st[5].bound < b0);
    stm_decoder_free(dec);
}

TEST_CASE("the RMS target's refusals change nothing", "[arrays][api]")
{
    Animation a = make_wave(9, 7, 3);
    stm_encoder *enc = nullptr;
    std::vector<uint8_t> out;
    uint32_t v, id;
    REQUIRE(stm_encoder_set_array_target_rms(nullptr, 0, 0.1, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_array_target_rms(enc, 0, 0.1, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    REQUIRE(stm_encoder_add_array(enc, "v", STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 0, &v) == STM_OK);
    REQUIRE(stm_encoder_add_array(enc, "id", STM_POINT_DATA, STM_DTYPE_INT32, 1, 0, &id) == STM_OK);
    REQUIRE(stm_encoder_set_array_target_rms(enc, v, 0, 0.01, 0) == STM_OK);
    REQUIRE(stm_encoder_set_array_target_rms(enc, id, 0.1, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("\"id\" is int32") != std::string::npos);
    REQUIRE(stm_encoder_set_array_target_rms(enc, 2, 0.1, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_array_target_rms(enc, v, -0.1, 0, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_array_target_rms(enc, v, 0, NAN, 0) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_array_target_rms(enc, v, 0, 0.01, INFINITY) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(stm_encoder_set_array_target_rms(enc, v, 0, 0.01, -1) == STM_ERROR_INVALID_ARGUMENT);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("RMS target") != std::string::npos);
    REQUIRE(stm_encoder_open_callback(enc, append_bytes, &out) == STM_OK);
    REQUIRE(stm_encoder_set_array_target_rms(enc, v, 0, 0.5, 0) == STM_ERROR_BAD_STATE);
    // The target of before the refusals holds: 1 % of the first batch's range.
    std::vector<float> vals(a.num_vertices * a.num_frames);
    std::vector<int32_t> ids(a.num_vertices * a.num_frames, 4);
    for (size_t k = 0; k < vals.size(); k++)
        vals[k] = (float)std::sin(0.37 * (double)k) * 3.0f;
    REQUIRE(stm_encoder_push_array(enc, v, vals.data(), a.num_frames) == STM_OK);
    REQUIRE(stm_encoder_push_array(enc, id, ids.data(), a.num_frames) == STM_OK);
    REQUIRE(stm_encoder_push_frames(enc, a.frame(0), a.num_frames, nullptr) == STM_OK);
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    stm_array_stats st;
    REQUIRE(stm_encoder_array_stats(enc, v, &st) == STM_OK);
    auto mm = std::minmax_element(vals.begin(), vals.end());
    double target = 0.01 * ((double)*mm.second - (double)*mm.first);
    REQUIRE(st.bound > 0);
    REQUIRE(st.rms_error <= target);
    REQUIRE(st.rms_error >= 0.5 * target);
    REQUIRE(stm_encoder_array_stats(enc, id, &st) == STM_OK);
    REQUIRE(st.bound == 0);
    stm_encoder_free(enc);
    // A target relative to a first batch of one value: RMS 0, stored exactly.
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    REQUIRE(stm_encoder_add_array(enc, "v", STM_POINT_DATA, STM_DTYPE_FLOAT32, 1, 0, &v) == STM_OK);
    REQUIRE(stm_encoder_set_array_bound(enc, v, 0.5, 0, 0) == STM_OK);
    REQUIRE(stm_encoder_set_array_target_rms(enc, v, 0, 0.01, 0) == STM_OK);
    out.clear();
    REQUIRE(stm_encoder_open_callback(enc, append_bytes, &out) == STM_OK);
    std::vector<float> flat(a.num_vertices, 2.5f);
    for (uint64_t f = 0; f < a.num_frames; f++) {
        if (f == 1)
            flat[3] = 7.25f;
        REQUIRE(stm_encoder_push_array(enc, v, flat.data(), 1) == STM_OK);
        REQUIRE(stm_encoder_push_frames(enc, a.frame(f), 1, nullptr) == STM_OK);
    }
    REQUIRE(stm_encoder_finish(enc) == STM_OK);
    REQUIRE(stm_encoder_array_stats(enc, v, &st) == STM_OK);
    REQUIRE(st.bound == 0);
    REQUIRE(st.rms_error == 0);
    stm_encoder_free(enc);
}
