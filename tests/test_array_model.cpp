// Residual model 1 of the array coder (format 1.8, issue 15): contexts from the decoded
// neighbours, count-based adaptation and logistic mixing (fields/array_codec.c).  Every
// float dtype and bound round trips with it, each value within its bound; frames are
// reached in any order; the block's model byte is checked (unknown models, model 1 in
// an exact block or under a header older than 1.8: corrupt); damaged blocks stay
// within their bytes; chosen by size, a block is never larger than model 0's, and is
// model 0's bytes when model 0 wins.  (test_arrays.cpp: files with a bounded float array
// are 1.8, others keep their version.)
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

extern "C" {
#include "fields/array_codec.h"
#include "mesh.h"
}

using namespace stmtest;

namespace {

// A quad grid of nx x ny vertices with shuffled ids and its mesh order.
struct Grid {
    uint32_t nx, ny, n;
    std::vector<uint32_t> id;
    std::vector<uint8_t> types;
    std::vector<uint32_t> offsets{0}, points;
    stm__mem mem;
    stm__graph graph{};
    stm__array_mesh mesh{};

    Grid(uint32_t x, uint32_t y, uint32_t seed) : nx(x), ny(y), n(x * y), id(n)
    {
        for (uint32_t i = 0; i < n; i++)
            id[i] = i;
        std::mt19937 rng(seed);
        std::shuffle(id.begin(), id.end(), rng);
        for (uint32_t j = 0; j + 1 < ny; j++)
            for (uint32_t i = 0; i + 1 < nx; i++) {
                uint32_t q[4] = {id[j * nx + i], id[j * nx + i + 1], id[(j + 1) * nx + i + 1],
                                 id[(j + 1) * nx + i]};
                points.insert(points.end(), q, q + 4);
                offsets.push_back((uint32_t)points.size());
                types.push_back(STM_CELL_QUAD);
            }
        stm__mem_init(&mem, nullptr);
        REQUIRE(stm__graph_build(&mem, &graph, n, types.size(), types.data(), offsets.data(),
                                 points.data()) == STM_OK);
        stm__cells cells{n, types.size(), types.data(), offsets.data(), points.data()};
        REQUIRE(stm__array_mesh_build(&mem, &graph, &cells, &mesh) == STM_OK);
    }
    ~Grid()
    {
        stm__array_mesh_free(&mem, &mesh);
        stm__graph_free(&mem, &graph);
    }
    Grid(const Grid &) = delete;
    Grid &operator=(const Grid &) = delete;
};

// A rough vibrating field: smooth in space and time, with noise of `rough` and, when
// `specials`, NaN, infinities, huge values and -0 here and there (escapes).
std::vector<double> field(const Grid &g, uint32_t frames, uint32_t comps, double rough,
                          bool specials, uint32_t seed)
{
    std::vector<double> v((size_t)frames * g.n * comps);
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0, 1);
    for (uint32_t f = 0; f < frames; f++)
        for (uint32_t y = 0; y < g.ny; y++)
            for (uint32_t x = 0; x < g.nx; x++)
                for (uint32_t c = 0; c < comps; c++) {
                    size_t k = ((size_t)f * g.n + g.id[y * g.nx + x]) * comps + c;
                    double s = std::sin(0.2 * x + 0.1 * c) * std::cos(0.15 * y) *
                                   std::sin(0.4 * f + c) * 50.0 +
                               (x < 3 ? 20.0 * std::sin(1.3 * f + y) : 0.0) +
                               rough * noise(rng);
                    v[k] = s;
                }
    if (specials) {
        const double sp[5] = {std::numeric_limits<double>::quiet_NaN(),
                              std::numeric_limits<double>::infinity(), 1e300, -0.0,
                              -std::numeric_limits<double>::infinity()};
        for (size_t k = 11; k < v.size(); k += 331)
            v[k] = sp[(k / 331) % 5];
    }
    return v;
}

template <typename T> std::vector<uint8_t> as_bytes(const std::vector<double> &v)
{
    std::vector<uint8_t> out(v.size() * sizeof(T));
    for (size_t k = 0; k < v.size(); k++) {
        T x = (T)v[k];
        std::memcpy(out.data() + k * sizeof(T), &x, sizeof(T));
    }
    return out;
}

double value_at(stm_dtype d, const uint8_t *p, size_t k)
{
    if (d == STM_DTYPE_FLOAT32) {
        float x;
        std::memcpy(&x, p + 4 * k, 4);
        return x;
    }
    double x;
    std::memcpy(&x, p + 8 * k, 8);
    return x;
}

std::vector<uint8_t> code(const stm__array_shape &shape, const void *values, double bound,
                          unsigned models, stm__array_figures *fig = nullptr)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__buf out;
    stm__buf_init(&out, &mem);
    char detail[256] = "";
    stm__array_figures f{};
    INFO(detail);
    REQUIRE(stm__array_encode_models(&mem, &shape, values, bound, models, &out, &f, detail) ==
            STM_OK);
    REQUIRE(f.mismatch == 0);
    if (fig)
        *fig = f;
    std::vector<uint8_t> bytes(out.data, out.data + out.size);
    stm__buf_free(&out);
    return bytes;
}

// Every frame in order, through a cursor opened for a file of minor version `minor`.
std::vector<uint8_t> decode(const stm__array_shape &shape, const std::vector<uint8_t> &b,
                            unsigned minor = STM_FORMAT_VERSION_MINOR)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__array_cursor cur;
    char detail[256] = "";
    size_t frame = (size_t)shape.num_tuples * shape.components * stm_dtype_size(shape.dtype);
    std::vector<uint8_t> out(frame * shape.num_frames);
    REQUIRE(stm__array_cursor_open(&cur, &mem, &shape, b.data(), b.size(), minor, detail) ==
            STM_OK);
    for (uint32_t f = 0; f < shape.num_frames; f++)
        REQUIRE(stm__array_cursor_next(&cur, out.data() + f * frame, detail) == STM_OK);
    REQUIRE(stm__array_cursor_next(&cur, out.data(), detail) == STM_ERROR_CORRUPT);
    stm__array_cursor_free(&cur);
    return out;
}

stm_status open_status(const stm__array_shape &shape, const std::vector<uint8_t> &b,
                       unsigned minor)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__array_cursor cur;
    char detail[256] = "";
    stm_status st = stm__array_cursor_open(&cur, &mem, &shape, b.data(), b.size(), minor, detail);
    stm__array_cursor_free(&cur);
    return st;
}

}  // namespace

TEST_CASE("array model 1 round trips every float dtype and bound, every value within it",
          "[arrays][model1]")
{
    Grid g(17, 9, 3);
    for (bool mesh : {true, false})
        for (stm_dtype dtype : {STM_DTYPE_FLOAT32, STM_DTYPE_FLOAT64})
            for (uint32_t comps : {1u, 3u})
                for (double rel : {1e-2, 1e-4, 1e-7})
                    for (bool specials : {false, true}) {
                        const uint32_t frames = 37;  // three chunks, the last one short
                        auto v = field(g, frames, comps, 0.3, specials, 5 + comps);
                        auto bytes = dtype == STM_DTYPE_FLOAT32 ? as_bytes<float>(v)
                                                                : as_bytes<double>(v);
                        stm__array_shape shape{dtype, comps, g.n, frames,
                                               mesh ? &g.mesh : nullptr};
                        const double bound = rel * 100.0;
                        INFO("mesh " << mesh << " dtype " << stm_dtype_name(dtype) << " comps "
                                     << comps << " bound " << bound << " specials " << specials);
                        stm__array_figures fig{};
                        auto blk = code(shape, bytes.data(), bound, STM__ARRAY_MODELS_MIXED, &fig);
                        REQUIRE(blk[1] == 1);  // a grid block
                        REQUIRE(blk[4] == 1);  // with model 1
                        REQUIRE(blk[5] == 0);
                        REQUIRE(blk[6] == 0);
                        REQUIRE(blk[7] == 0);
                        REQUIRE(stm__array_block_uses_mesh(blk.data(), blk.size()) == (int)mesh);
                        auto got = decode(shape, blk);
                        double worst = 0;
                        uint64_t escaped = 0;
                        for (size_t k = 0; k < v.size(); k++) {
                            double x = value_at(dtype, bytes.data(), k);
                            double y = value_at(dtype, got.data(), k);
                            if (std::isfinite(x)) {
                                double e = std::fabs(y - x);
                                REQUIRE(e <= bound);
                                worst = std::max(worst, e);
                            } else {
                                // Not finite: stored as it is, bit for bit.
                                REQUIRE(std::memcmp(bytes.data() + k * stm_dtype_size(dtype),
                                                    got.data() + k * stm_dtype_size(dtype),
                                                    stm_dtype_size(dtype)) == 0);
                                escaped++;
                            }
                        }
                        REQUIRE(worst == fig.max_error);
                        REQUIRE(fig.exact_values >= escaped);
                    }
}

TEST_CASE("array model 1 reaches every frame in any order as the sequential read",
          "[arrays][model1]")
{
    Grid g(12, 11, 8);
    const uint32_t frames = 50, comps = 2;
    auto v = field(g, frames, comps, 1.0, true, 9);
    auto bytes = as_bytes<float>(v);
    stm__array_shape shape{STM_DTYPE_FLOAT32, comps, g.n, frames, &g.mesh};
    auto blk = code(shape, bytes.data(), 0.01, STM__ARRAY_MODELS_MIXED);
    REQUIRE(blk[4] == 1);
    auto all = decode(shape, blk);
    const size_t frame = (size_t)g.n * comps * 4;
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    stm__array_cursor cur;
    char detail[256] = "";
    REQUIRE(stm__array_cursor_open(&cur, &mem, &shape, blk.data(), blk.size(), 8, detail) ==
            STM_OK);
    std::mt19937 rng(4);
    std::vector<uint8_t> one(frame);
    for (int i = 0; i < 120; i++) {
        uint32_t f = rng() % frames;
        INFO("frame " << f);
        REQUIRE(stm__array_cursor_seek(&cur, f, detail) == STM_OK);
        REQUIRE(stm__array_cursor_next(&cur, one.data(), detail) == STM_OK);
        REQUIRE(std::memcmp(one.data(), all.data() + f * frame, frame) == 0);
    }
    stm__array_cursor_free(&cur);
}

TEST_CASE("array blocks refuse an unknown model, model 1 outside a grid block and model 1 "
          "under a header older than 1.8",
          "[arrays][model1]")
{
    Grid g(10, 8, 1);
    const uint32_t frames = 20;
    auto v = field(g, frames, 1, 0.5, false, 2);
    stm__array_shape shape{STM_DTYPE_FLOAT64, 1, g.n, frames, &g.mesh};
    auto one = code(shape, v.data(), 0.05, STM__ARRAY_MODELS_MIXED);
    auto zero = code(shape, v.data(), 0.05, STM__ARRAY_MODELS_BASIC);
    REQUIRE(one[4] == 1);
    REQUIRE(zero[4] == 0);
    // Model 1 needs format 1.8; model 0 reads under every version.
    REQUIRE(open_status(shape, one, 8) == STM_OK);
    REQUIRE(open_status(shape, one, 7) == STM_ERROR_CORRUPT);
    REQUIRE(open_status(shape, one, 3) == STM_ERROR_CORRUPT);
    REQUIRE(open_status(shape, zero, 3) == STM_OK);
    REQUIRE(open_status(shape, zero, 8) == STM_OK);
    // Unknown models and the reserved bytes after the model.
    for (uint8_t m : {2, 3, 128, 255}) {
        auto bad = one;
        bad[4] = m;
        REQUIRE(open_status(shape, bad, 8) == STM_ERROR_CORRUPT);
    }
    for (size_t at : {5, 6, 7}) {
        auto bad = one;
        bad[at] = 1;
        REQUIRE(open_status(shape, bad, 8) == STM_ERROR_CORRUPT);
    }
    // Model 1 on an exact block (mode 0): corrupt; the encoder never writes it.
    auto exact = code(shape, v.data(), 0, STM__ARRAY_MODELS_ALL);
    REQUIRE(exact[4] == 0);
    if (exact[1] == 0) {
        auto bad = exact;
        bad[4] = 1;
        REQUIRE(open_status(shape, bad, 8) == STM_ERROR_CORRUPT);
    }
    // A model 0 block read as model 1 (and the reverse) gives garbage but stays within
    // its bytes: OK or corrupt, never a read beyond.
    for (int swap = 0; swap < 2; swap++) {
        auto bad = swap ? one : zero;
        bad[4] = (uint8_t)(1 - bad[4]);
        stm__mem mem;
        stm__mem_init(&mem, nullptr);
        stm__array_cursor cur;
        char detail[256] = "";
        std::vector<uint8_t> frame(g.n * 8);
        stm_status st = stm__array_cursor_open(&cur, &mem, &shape, bad.data(), bad.size(), 8,
                                               detail);
        for (uint32_t f = 0; st == STM_OK && f < frames; f++)
            st = stm__array_cursor_next(&cur, frame.data(), detail);
        REQUIRE((st == STM_OK || st == STM_ERROR_CORRUPT));
        stm__array_cursor_free(&cur);
    }
}

TEST_CASE("array model 1 blocks cut short or damaged stay within their bytes",
          "[arrays][model1]")
{
    Grid g(9, 9, 6);
    const uint32_t frames = 33, comps = 3;
    auto v = field(g, frames, comps, 2.0, true, 7);
    stm__array_shape shape{STM_DTYPE_FLOAT64, comps, g.n, frames, &g.mesh};
    auto blk = code(shape, v.data(), 1e-3, STM__ARRAY_MODELS_MIXED);
    REQUIRE(blk[4] == 1);
    std::mt19937 rng(12);
    for (int trial = 0; trial < 200; trial++) {
        auto bad = blk;
        size_t size = bad.size();
        if (trial % 3 == 0)
            size = 16 + rng() % (bad.size() - 16);  // cut short
        else
            for (int k = 0; k < 1 + trial % 4; k++)  // a few bytes of the streams changed
                bad[16 + rng() % (bad.size() - 16)] ^= (uint8_t)(1 + rng() % 255);
        // Exactly the block's bytes, so that a sanitizer sees any read beyond.
        std::vector<uint8_t> exact(bad.begin(), bad.begin() + (std::ptrdiff_t)size);
        stm__mem mem;
        stm__mem_init(&mem, nullptr);
        stm__array_cursor cur;
        char detail[256] = "";
        std::vector<uint8_t> frame(g.n * comps * 8);
        stm_status st = stm__array_cursor_open(&cur, &mem, &shape, exact.data(), exact.size(), 8,
                                               detail);
        for (uint32_t f = 0; st == STM_OK && f < frames; f++)
            st = stm__array_cursor_next(&cur, frame.data(), detail);
        REQUIRE((st == STM_OK || st == STM_ERROR_CORRUPT));
        if (trial % 3 == 0)
            REQUIRE(st == STM_ERROR_CORRUPT);
        stm__array_cursor_free(&cur);
    }
}

TEST_CASE("array blocks chosen by size are never larger than model 0's and are its bytes "
          "when it wins",
          "[arrays][model1]")
{
    Grid g(20, 12, 5);
    int ones = 0, zeros = 0;
    for (bool mesh : {true, false})
        for (double rough : {0.0, 0.05, 1.0, 30.0})
            for (double bound : {1e-1, 1e-3})
                for (uint32_t frames : {1u, 3u, 40u}) {
                    auto v = field(g, frames, 2, rough, rough > 10, 17);
                    stm__array_shape shape{STM_DTYPE_FLOAT32, 2, g.n, frames,
                                           mesh ? &g.mesh : nullptr};
                    auto bytes = as_bytes<float>(v);
                    auto both = code(shape, bytes.data(), bound, STM__ARRAY_MODELS_ALL);
                    auto basic = code(shape, bytes.data(), bound, STM__ARRAY_MODELS_BASIC);
                    auto mixed = code(shape, bytes.data(), bound, STM__ARRAY_MODELS_MIXED);
                    INFO("mesh " << mesh << " rough " << rough << " bound " << bound
                                 << " frames " << frames << ": " << both.size() << " chosen, "
                                 << basic.size() << " model 0, " << mixed.size() << " model 1");
                    REQUIRE(both.size() <= basic.size());
                    REQUIRE(both.size() <= mixed.size());
                    if (both[4] == 0) {
                        REQUIRE(both == basic);
                        zeros++;
                    } else {
                        ones++;
                    }
                    REQUIRE(decode(shape, both).size() == bytes.size());
                }
    // Model 1 wins on these fields (model 0 on none of them, as on the beam's arrays:
    // docs/fields.md).
    INFO(ones << " blocks with model 1, " << zeros << " with model 0");
    REQUIRE(ones > 0);
}
