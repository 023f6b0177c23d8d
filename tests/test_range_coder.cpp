// The adaptive binary range coder and the signed integer model (range_coder.h): round
// trips of bits, direct bits and integers, coded sizes against the entropy, the cost
// estimate, and decoding of truncated and garbage streams.
extern "C" {
#include "coding/counted_model.h"
#include "coding/range_coder.h"
}

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <map>
#include <random>
#include <vector>

namespace {

// An encoder writing into its own buffer; bytes() finishes and returns the stream.
struct Enc {
    stm__mem mem;
    stm__buf buf;
    stm__rc_enc rc;
    Enc()
    {
        stm__mem_init(&mem, nullptr);
        stm__buf_init(&buf, &mem);
        stm__rc_enc_init(&rc, &buf);
    }
    ~Enc() { stm__buf_free(&buf); }
    Enc(const Enc &) = delete;
    Enc &operator=(const Enc &) = delete;
    std::vector<uint8_t> bytes()
    {
        REQUIRE(stm__rc_enc_finish(&rc) == STM_OK);
        return std::vector<uint8_t>(buf.data, buf.data + buf.size);
    }
};

// A decoder over a copy of the stream of exactly its size, so that the address
// sanitizer sees any read past the end.
struct Dec {
    std::vector<uint8_t> data;
    stm__rc_dec rc;
    explicit Dec(const std::vector<uint8_t> &bytes) : data(bytes)
    {
        stm__rc_dec_init(&rc, data.empty() ? nullptr : data.data(), data.size());
    }
};

// Two-sided geometric ("discrete Laplacian") values with P(|v| = k) ~ exp(-k / scale).
std::vector<int32_t> laplacian(size_t n, double scale, uint32_t seed)
{
    std::mt19937 rng(seed);
    std::geometric_distribution<int32_t> mag(1.0 - std::exp(-1.0 / scale));
    std::bernoulli_distribution neg(0.5);
    std::vector<int32_t> v(n);
    for (auto &x : v) {
        int32_t m = mag(rng);
        x = neg(rng) ? -m : m;
    }
    return v;
}

// Empirical order-0 entropy of the values, in bits per value.
double entropy_bits(const std::vector<int32_t> &v)
{
    std::map<int32_t, size_t> count;
    for (int32_t x : v)
        count[x]++;
    double h = 0.0;
    for (const auto &c : count) {
        double p = (double)c.second / (double)v.size();
        h -= p * std::log2(p);
    }
    return h;
}

std::vector<uint8_t> encode_ints(const std::vector<int32_t> &v, unsigned ctx = 0)
{
    Enc enc;
    stm__int_model m;
    stm__int_model_init(&m);
    for (int32_t x : v)
        stm__rc_enc_int(&enc.rc, &m, ctx, x);
    return enc.bytes();
}

void check_ints(const std::vector<uint8_t> &bytes, const std::vector<int32_t> &v,
                unsigned ctx = 0)
{
    Dec dec(bytes);
    stm__int_model m;
    stm__int_model_init(&m);
    for (size_t i = 0; i < v.size(); i++) {
        int32_t x = stm__rc_dec_int(&dec.rc, &m, ctx);
        if (x != v[i]) {
            INFO("value " << i << " of " << v.size());
            REQUIRE(x == v[i]);
        }
    }
    REQUIRE(stm__rc_dec_overrun(&dec.rc) == 0);
}

constexpr int32_t kMax = 2147483647; // 2^31 - 1

} // namespace

TEST_CASE("range coder: adaptive bits round trip", "[range_coder]")
{
    std::mt19937 rng(1);
    for (double p1 : {0.5, 0.05, 0.95, 0.001, 0.999, 0.3}) {
        CAPTURE(p1);
        const size_t n = 200000;
        std::bernoulli_distribution bit(p1);
        std::vector<int> bits(n);
        for (auto &b : bits)
            b = bit(rng);
        Enc enc;
        stm__rc_prob p = STM__RC_PROB_INIT;
        for (int b : bits)
            stm__rc_enc_bit(&enc.rc, &p, b);
        std::vector<uint8_t> bytes = enc.bytes();

        Dec dec(bytes);
        stm__rc_prob q = STM__RC_PROB_INIT;
        for (size_t i = 0; i < n; i++)
            REQUIRE(stm__rc_dec_bit(&dec.rc, &q) == bits[i]);
        REQUIRE(q == p);
        REQUIRE(stm__rc_dec_overrun(&dec.rc) == 0);
        REQUIRE(dec.rc.overrun <= STM__RC_SLACK);

        // The size stays close to the entropy of the source.  The shift-5 adaptation
        // costs about 0.01 bit per bit on a stationary source, which is a larger share
        // of a skewed source; at the extremes the 12-bit probabilities saturate.
        double h = -(p1 * std::log2(p1) + (1 - p1) * std::log2(1 - p1));
        double ideal = h * n / 8;
        if (p1 >= 0.2 && p1 <= 0.8)
            REQUIRE(bytes.size() < ideal * 1.03 + 16);
        else if (p1 >= 0.01 && p1 <= 0.99)
            REQUIRE(bytes.size() < ideal * 1.06 + 16);
        else
            REQUIRE(bytes.size() < n * 0.012 / 8 + ideal + 16);
    }
}

TEST_CASE("range coder: many contexts and short streams round trip", "[range_coder]")
{
    // Streams of 0 to 60 symbols exercise the flush; the mix of skewed contexts (the
    // probable bit being 1 pushes low up and makes carries and 0xFF runs frequent)
    // and direct bits exercises the carry handling.
    std::mt19937 rng(2);
    std::uniform_int_distribution<int> len(0, 60), kind(0, 3), width(0, 32);
    for (int trial = 0; trial < 3000; trial++) {
        int n = trial < 2000 ? len(rng) : 2000;
        struct Sym {
            int kind;
            uint32_t value;
            int nbits;
        };
        std::vector<Sym> syms;
        const double p1[4] = {0.5, 0.98, 0.02, 0.9999};
        for (int i = 0; i < n; i++) {
            Sym s;
            s.kind = kind(rng);
            s.nbits = width(rng);
            if (s.kind < 3)
                s.value = std::bernoulli_distribution(p1[(s.kind + trial) % 4])(rng);
            else
                s.value = (uint32_t)rng();
            syms.push_back(s);
        }
        Enc enc;
        stm__rc_prob pe[3] = {STM__RC_PROB_INIT, STM__RC_PROB_INIT, STM__RC_PROB_INIT};
        for (const Sym &s : syms) {
            if (s.kind < 3)
                stm__rc_enc_bit(&enc.rc, &pe[s.kind], (int)s.value);
            else
                stm__rc_enc_direct(&enc.rc, s.value, s.nbits);
        }
        std::vector<uint8_t> bytes = enc.bytes();
        Dec dec(bytes);
        stm__rc_prob pd[3] = {STM__RC_PROB_INIT, STM__RC_PROB_INIT, STM__RC_PROB_INIT};
        for (size_t i = 0; i < syms.size(); i++) {
            const Sym &s = syms[i];
            CAPTURE(trial, i);
            if (s.kind < 3) {
                REQUIRE(stm__rc_dec_bit(&dec.rc, &pd[s.kind]) == (int)s.value);
            } else {
                uint32_t mask = s.nbits == 32 ? 0xFFFFFFFFu : (1u << s.nbits) - 1u;
                REQUIRE(stm__rc_dec_direct(&dec.rc, s.nbits) == (s.value & mask));
            }
        }
        REQUIRE(stm__rc_dec_overrun(&dec.rc) == 0);
    }
}

TEST_CASE("range coder: long carry chains", "[range_coder]")
{
    // Always coding the improbable bit 1 of a context pinned at p(0) close to 1 adds
    // most of the range to low each time; direct all-ones runs do the same.
    for (int variant = 0; variant < 2; variant++) {
        Enc enc;
        std::vector<int> bits;
        for (int i = 0; i < 20000; i++) {
            stm__rc_prob p = 4000; // not adapted: the same skew every time
            int b = variant == 0 ? 1 : (i % 97 == 0 ? 0 : 1);
            stm__rc_enc_bit(&enc.rc, &p, b);
            stm__rc_enc_direct(&enc.rc, 0xFFFFFFFFu, 32);
            bits.push_back(b);
        }
        std::vector<uint8_t> bytes = enc.bytes();
        Dec dec(bytes);
        for (int b : bits) {
            stm__rc_prob p = 4000;
            REQUIRE(stm__rc_dec_bit(&dec.rc, &p) == b);
            REQUIRE(stm__rc_dec_direct(&dec.rc, 32) == 0xFFFFFFFFu);
        }
        REQUIRE(stm__rc_dec_overrun(&dec.rc) == 0);
    }
}

TEST_CASE("range coder: direct bits of every width", "[range_coder]")
{
    std::mt19937 rng(3);
    std::vector<std::pair<uint32_t, int>> vals;
    for (int rep = 0; rep < 50; rep++)
        for (int w = 0; w <= 32; w++) {
            uint32_t mask = w == 32 ? 0xFFFFFFFFu : (1u << w) - 1u;
            uint32_t r = (uint32_t)rng();
            // Random values, all zeros and all ones of the width; bits above the width
            // are ignored.
            uint32_t v = rep == 0 ? 0u : rep == 1 ? mask : rep == 2 ? 0xFFFFFFFFu : r;
            vals.push_back({v, w});
        }
    Enc enc;
    for (const auto &v : vals)
        stm__rc_enc_direct(&enc.rc, v.first, v.second);
    std::vector<uint8_t> bytes = enc.bytes();
    size_t total_bits = 0;
    for (const auto &v : vals)
        total_bits += (size_t)v.second;
    REQUIRE(bytes.size() <= total_bits / 8 + 5);

    Dec dec(bytes);
    for (const auto &v : vals) {
        uint32_t mask = v.second == 32 ? 0xFFFFFFFFu : (1u << v.second) - 1u;
        REQUIRE(stm__rc_dec_direct(&dec.rc, v.second) == (v.first & mask));
    }
    REQUIRE(stm__rc_dec_overrun(&dec.rc) == 0);
}

TEST_CASE("range coder: the empty stream", "[range_coder]")
{
    Enc enc;
    std::vector<uint8_t> bytes = enc.bytes();
    REQUIRE(bytes.empty());
    Dec dec(bytes);
    REQUIRE(stm__rc_dec_overrun(&dec.rc) == 0);

    // A few symbols make a stream of a few bytes.
    Enc enc2;
    stm__int_model m;
    stm__int_model_init(&m);
    stm__rc_enc_int(&enc2.rc, &m, 0, 5);
    std::vector<uint8_t> small = enc2.bytes();
    REQUIRE(small.size() >= 1);
    REQUIRE(small.size() <= 4);
    check_ints(small, {5});
}

TEST_CASE("range coder: the stream is appended and deterministic", "[range_coder]")
{
    std::vector<int32_t> v = laplacian(5000, 20.0, 4);
    std::vector<uint8_t> plain = encode_ints(v);
    REQUIRE(encode_ints(v) == plain);

    stm__mem mem;
    stm__buf buf;
    stm__mem_init(&mem, nullptr);
    stm__buf_init(&buf, &mem);
    REQUIRE(stm__buf_append(&buf, "head", 4) != nullptr);
    stm__rc_enc rc;
    stm__rc_enc_init(&rc, &buf);
    stm__int_model m;
    stm__int_model_init(&m);
    for (int32_t x : v)
        stm__rc_enc_int(&rc, &m, 0, x);
    REQUIRE(stm__rc_enc_finish(&rc) == STM_OK);
    REQUIRE(buf.size == 4 + plain.size());
    REQUIRE(std::memcmp(buf.data, "head", 4) == 0);
    REQUIRE(std::memcmp(buf.data + 4, plain.data(), plain.size()) == 0);
    stm__buf_free(&buf);
}

namespace {
struct FailingAllocator {
    int left; // allocations that succeed
    static void *alloc(void *opaque, size_t size)
    {
        auto *a = static_cast<FailingAllocator *>(opaque);
        if (a->left-- <= 0)
            return nullptr;
        return std::malloc(size);
    }
    static void release(void *, void *ptr) { std::free(ptr); }
};
} // namespace

TEST_CASE("range coder: a failed append is reported by finish", "[range_coder]")
{
    std::vector<int32_t> v = laplacian(20000, 50.0, 5); // well over 256 bytes
    for (int allowed : {0, 1}) {
        FailingAllocator fa{allowed};
        stm_allocator hooks{&FailingAllocator::alloc, &FailingAllocator::release, &fa};
        stm__mem mem;
        stm__mem_init(&mem, &hooks);
        stm__buf buf;
        stm__buf_init(&buf, &mem);
        stm__rc_enc rc;
        stm__rc_enc_init(&rc, &buf);
        stm__int_model m;
        stm__int_model_init(&m);
        for (int32_t x : v)
            stm__rc_enc_int(&rc, &m, 0, x);
        REQUIRE(stm__rc_enc_finish(&rc) == STM_ERROR_OUT_OF_MEMORY);
        stm__buf_free(&buf);
    }
}

TEST_CASE("range coder: Laplacian integers round trip near their entropy", "[range_coder]")
{
    // Within 3% from about 1 bit per value up (at 100000 values the empirical entropy
    // of much wider sources falls short of the true one).  Below, the adaptation cost
    // of the zero flag (see above) is a larger share: 4.6% at 0.26 bit per value.
    for (double scale : {0.3, 0.6, 1.0, 4.0, 30.0, 1000.0}) {
        CAPTURE(scale);
        std::vector<int32_t> v = laplacian(100000, scale, 6);
        std::vector<uint8_t> bytes = encode_ints(v);
        check_ints(bytes, v);
        double h = entropy_bits(v) * (double)v.size() / 8.0;
        CAPTURE(bytes.size(), h);
        REQUIRE((double)bytes.size() <= h * (scale < 0.5 ? 1.06 : 1.03) + 16);
    }
}

TEST_CASE("range coder: runs of zeros cost almost nothing", "[range_coder]")
{
    std::vector<int32_t> zeros(100000, 0);
    std::vector<uint8_t> bytes = encode_ints(zeros);
    CAPTURE(bytes.size());
    REQUIRE(bytes.size() < 200);
    check_ints(bytes, zeros);

    // Zeros with rare outliers.
    std::vector<int32_t> v(100000, 0);
    for (size_t i = 0; i < v.size(); i += 1000)
        v[i] = (int32_t)(i % 7) - 3;
    bytes = encode_ints(v);
    REQUIRE(bytes.size() < 400);
    check_ints(bytes, v);
}

TEST_CASE("range coder: extreme values and every bit length class", "[range_coder]")
{
    std::mt19937 rng(7);
    std::vector<int32_t> v = {kMax, -kMax, 1, -1, 0, kMax, kMax - 1, -(kMax - 1)};
    for (int e = 0; e <= 30; e++) {
        uint32_t lo = 1u << e, hi = (uint32_t)((2ull << e) - 1);
        std::uniform_int_distribution<uint32_t> in(lo, hi);
        for (uint32_t m : {lo, hi, lo + (hi - lo) / 2, in(rng), in(rng), in(rng)}) {
            v.push_back((int32_t)m);
            v.push_back(-(int32_t)m);
        }
    }
    std::shuffle(v.begin() + 8, v.end(), rng);
    for (unsigned ctx = 0; ctx < STM__INT_CTX; ctx++)
        check_ints(encode_ints(v, ctx), v, ctx);

    // Repeated, so the adaptive contexts of the large classes are well trained.
    std::vector<int32_t> rep;
    for (int i = 0; i < 50; i++)
        rep.insert(rep.end(), v.begin(), v.end());
    check_ints(encode_ints(rep), rep);

    // INT32_MIN is not a valid input; it is coded as -(2^31-1) rather than breaking.
    std::vector<uint8_t> bytes = encode_ints({INT32_MIN, 3});
    check_ints(bytes, {-kMax, 3});
}

TEST_CASE("range coder: integers with mixed contexts", "[range_coder]")
{
    // Each context sees a different source; ctx values past the last set act as the
    // last one.
    std::mt19937 rng(8);
    const size_t n = 60000;
    std::vector<int32_t> small = laplacian(n, 0.5, 9), mid = laplacian(n, 8, 10),
                         big = laplacian(n, 5000, 11);
    std::vector<unsigned> ctx(n);
    std::vector<int32_t> v(n);
    std::uniform_int_distribution<unsigned> pick(0, 4);
    for (size_t i = 0; i < n; i++) {
        ctx[i] = pick(rng);
        v[i] = ctx[i] == 0 ? small[i] : ctx[i] == 1 ? mid[i] : big[i];
    }
    Enc enc;
    stm__int_model m;
    stm__int_model_init(&m);
    for (size_t i = 0; i < n; i++)
        stm__rc_enc_int(&enc.rc, &m, ctx[i], v[i]);
    std::vector<uint8_t> bytes = enc.bytes();

    Dec dec(bytes);
    stm__int_model md;
    stm__int_model_init(&md);
    for (size_t i = 0; i < n; i++)
        REQUIRE(stm__rc_dec_int(&dec.rc, &md, ctx[i]) == v[i]);
    REQUIRE(stm__rc_dec_overrun(&dec.rc) == 0);
    REQUIRE(std::memcmp(&m, &md, sizeof m) == 0);

    // Separating the sources by context pays: one context for all costs more.
    std::vector<uint8_t> one = encode_ints(v, 0);
    REQUIRE(bytes.size() < one.size());
}

TEST_CASE("range coder: the cost estimate matches the coded size", "[range_coder]")
{
    for (double scale : {0.5, 6.0, 300.0}) {
        CAPTURE(scale);
        std::vector<int32_t> v = laplacian(50000, scale, 12);
        Enc enc;
        stm__int_model m;
        stm__int_model_init(&m);
        double cost = 0.0;
        for (int32_t x : v) {
            stm__int_model before = m;
            double c = stm__int_model_cost(&m, 0, x);
            REQUIRE(std::memcmp(&before, &m, sizeof m) == 0);
            REQUIRE(c > 0.0);
            cost += c;
            stm__rc_enc_int(&enc.rc, &m, 0, x);
        }
        double bits = 8.0 * (double)enc.bytes().size();
        CAPTURE(cost, bits);
        // The coder adds a fraction of a percent and the flush.
        REQUIRE(bits <= cost * 1.005 + 40);
        REQUIRE(bits >= cost * 0.995 - 40);

        // The estimate of a trained model predicts the size of more of the same.
        std::vector<int32_t> w = laplacian(50000, scale, 13);
        double predicted = 0.0;
        for (int32_t x : w)
            predicted += stm__int_model_cost(&m, 0, x);
        double actual = 8.0 * (double)encode_ints(w).size();
        REQUIRE(predicted <= actual * 1.1 + 64);
        REQUIRE(predicted >= actual * 0.9 - 64);
    }

    // A fresh model: zero costs one bit, and larger magnitudes cost more.
    stm__int_model m;
    stm__int_model_init(&m);
    REQUIRE(stm__int_model_cost(&m, 0, 0) == Approx(1.0));
    REQUIRE(stm__int_model_cost(&m, 2, 1) == Approx(3.0));
    REQUIRE(stm__int_model_cost(&m, 0, -1) == Approx(3.0));
    REQUIRE(stm__int_model_cost(&m, 0, kMax) == Approx(2.0 + 30.0 + 30.0));
    REQUIRE(stm__int_model_cost(&m, 1, 100) > stm__int_model_cost(&m, 1, 10));
}

TEST_CASE("range coder: truncated streams report an overrun", "[range_coder]")
{
    std::vector<int32_t> v = laplacian(20000, 10.0, 14);
    std::vector<uint8_t> bytes = encode_ints(v);
    REQUIRE(bytes.size() > 1000);
    for (size_t cut : {(size_t)0, (size_t)1, (size_t)10, bytes.size() / 3, bytes.size() / 2,
                       bytes.size() - 200, bytes.size() - 64}) {
        CAPTURE(cut);
        std::vector<uint8_t> part(bytes.begin(), bytes.begin() + (std::ptrdiff_t)cut);
        Dec dec(part);
        stm__int_model m;
        stm__int_model_init(&m);
        for (size_t i = 0; i < v.size(); i++) {
            int32_t x = stm__rc_dec_int(&dec.rc, &m, 0);
            REQUIRE(x >= -kMax);
        }
        REQUIRE(stm__rc_dec_overrun(&dec.rc) == 1);
    }
    // Every cut decodes without crashing; cuts of more than the slack are detected as
    // long as enough symbols follow the cut.
    for (size_t cut = 0; cut <= bytes.size(); cut += 37) {
        std::vector<uint8_t> part(bytes.begin(), bytes.begin() + (std::ptrdiff_t)cut);
        Dec dec(part);
        stm__int_model m;
        stm__int_model_init(&m);
        for (size_t i = 0; i < v.size(); i++)
            (void)stm__rc_dec_int(&dec.rc, &m, 0);
        if (cut + 64 < bytes.size())
            REQUIRE(stm__rc_dec_overrun(&dec.rc) == 1);
    }
}

TEST_CASE("range coder: garbage streams decode safely", "[range_coder]")
{
    std::mt19937 rng(15);
    std::uniform_int_distribution<int> byte(0, 255);
    for (size_t size : {(size_t)0, (size_t)1, (size_t)3, (size_t)4, (size_t)5, (size_t)17,
                        (size_t)100, (size_t)5000}) {
        for (int fill = 0; fill < 4; fill++) {
            std::vector<uint8_t> junk(size);
            for (auto &b : junk)
                b = fill == 0 ? (uint8_t)byte(rng) : fill == 1 ? 0xFF : fill == 2 ? 0 : 0x80;
            Dec dec(junk);
            stm__int_model m;
            stm__int_model_init(&m);
            stm__rc_prob p = STM__RC_PROB_INIT;
            for (int i = 0; i < 3000; i++) {
                int32_t x = stm__rc_dec_int(&dec.rc, &m, (unsigned)i);
                REQUIRE(x >= -kMax);
                REQUIRE(x <= kMax);
                int b = stm__rc_dec_bit(&dec.rc, &p);
                REQUIRE((b == 0 || b == 1));
                (void)stm__rc_dec_direct(&dec.rc, i % 33);
            }
            REQUIRE(dec.rc.p <= dec.rc.end);
            std::vector<stm__rc_prob> probs(sizeof m / sizeof(stm__rc_prob));
            std::memcpy(probs.data(), &m, sizeof m);
            probs.push_back(p);
            for (stm__rc_prob q : probs)
                REQUIRE((q > 0 && q < (1u << STM__RC_PROB_BITS)));
        }
    }
}

// ---- The counted two-rate model (counted_model.h, codec 3's model 1) ----------------

namespace {

// One context of docs/format.md's rule, written out as the format states it (the
// model's own code keeps its q and takes its rates from a table, and updates data bits
// without a branch; these tests hold it to the rule).
struct RefCtx {
    uint32_t f = 32768, s = 32768, n = 0;
    uint32_t q() const
    {
        uint32_t v = (f + s) >> 5;
        return v < 31 ? 31 : v > 4065 ? 4065 : v;
    }
    void update(int bit)
    {
        uint32_t r = (uint32_t)std::lround(131072.0 / (2.0 * n + 3.0));
        uint32_t rf = std::max(r, 4096u), rs = std::max(r, 512u);
        if (!bit) {
            f += ((65536 - f) * rf) >> 16;
            s += ((65536 - s) * rs) >> 16;
        } else {
            f -= (f * rf) >> 16;
            s -= (s * rs) >> 16;
        }
        if (n < 127)
            n++;
    }
};

bool same(const RefCtx &r, const stm__cint_ctx &c)
{
    return c.fast == r.f && c.slow == r.s && c.n == r.n && stm__cint_q(&c) == r.q();
}

} // namespace

TEST_CASE("counted model: the rate table is the format's formula", "[range_coder]")
{
    for (uint32_t n = 0; n <= STM__CINT_COUNT_MAX; n++) {
        uint32_t r = (uint32_t)std::lround(131072.0 / (2.0 * n + 3.0));
        INFO("n = " << n);
        REQUIRE(stm__cint_rate[n].fast == std::max(r, STM__CINT_FAST_FLOOR));
        REQUIRE(stm__cint_rate[n].slow == std::max(r, STM__CINT_SLOW_FLOOR));
    }
}

TEST_CASE("counted model: both updates follow the format's rule", "[range_coder]")
{
    // Runs of either bit drive the estimates to both ends (and q to both clamps),
    // random bits keep them in between; the steering update and the branchless one
    // must give the rule's state after every bit.
    std::mt19937 rng(7);
    for (int pattern = 0; pattern < 6; pattern++) {
        RefCtx ref;
        stm__cint_model m;
        stm__cint_model_init(&m);
        stm__cint_ctx a = m.zero[0], b = m.zero[0];
        REQUIRE(same(ref, a));
        for (int i = 0; i < 3000; i++) {
            int bit;
            switch (pattern) {
            case 0: bit = 0; break;
            case 1: bit = 1; break;
            case 2: bit = (i / 400) & 1; break;
            case 3: bit = (rng() % 16) == 0; break;
            case 4: bit = (rng() % 16) != 0; break;
            default: bit = (int)(rng() & 1u); break;
            }
            ref.update(bit);
            stm__cint_update(&a, bit);
            stm__cint_update_data(&b, bit);
            INFO("pattern " << pattern << " bit " << i);
            REQUIRE(same(ref, a));
            REQUIRE(same(ref, b));
        }
    }
}

TEST_CASE("counted model: integers round trip with every context", "[range_coder]")
{
    std::mt19937 rng(11);
    std::vector<int32_t> v;
    std::vector<unsigned> ctx, sctx;
    for (int i = 0; i < 20000; i++) {
        int32_t x;
        switch (rng() % 5) {
        case 0: x = 0; break;
        case 1: x = (int32_t)(rng() % 7) - 3; break;
        case 2: x = (int32_t)(rng() % 2001) - 1000; break;
        case 3: x = (int32_t)(rng() >> (rng() % 32)) * ((rng() & 1) ? 1 : -1); break;
        default: x = (rng() & 1) ? kMax : -kMax; break;
        }
        v.push_back(x);
        ctx.push_back(rng() % 7); // 5 and 6 act as 4
        sctx.push_back(rng() % 4); // 3 acts as 2
    }
    Enc enc;
    stm__cint_model me;
    stm__cint_model_init(&me);
    for (size_t i = 0; i < v.size(); i++)
        stm__rc_enc_cint(&enc.rc, &me, ctx[i], sctx[i], v[i]);
    Dec dec(enc.bytes());
    stm__cint_model md;
    stm__cint_model_init(&md);
    for (size_t i = 0; i < v.size(); i++) {
        int32_t x = stm__rc_dec_cint(&dec.rc, &md, ctx[i], sctx[i]);
        if (x != v[i]) {
            INFO("value " << i);
            REQUIRE(x == v[i]);
        }
    }
    REQUIRE(stm__rc_dec_overrun(&dec.rc) == 0);
    // The decoder's model ends in the encoder's state, context by context (fields,
    // not bytes: a context has a padding byte).
    const stm__cint_ctx *ce = (const stm__cint_ctx *)&me, *cd = (const stm__cint_ctx *)&md;
    for (size_t i = 0; i < sizeof(me) / sizeof(*ce); i++) {
        INFO("context " << i);
        REQUIRE(ce[i].fast == cd[i].fast);
        REQUIRE(ce[i].slow == cd[i].slow);
        REQUIRE(ce[i].q == cd[i].q);
        REQUIRE(ce[i].n == cd[i].n);
    }
}
