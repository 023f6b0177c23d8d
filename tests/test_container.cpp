// The .stm container (docs/format.md): a damaged segment is reported by its CRC, and
// foreign or newer streams are refused.  The exhaustive checks (a cut at every byte,
// every byte changed, a write failing at every call) are in test_robustness.cpp.
#include "test_support.hpp"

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

// Rewrites the header CRC after a deliberate change to the header.
void fix_header_crc(std::vector<uint8_t> &b)
{
    uint32_t size = b[12] | (b[13] << 8) | (b[14] << 16) | ((uint32_t)b[15] << 24);
    uint32_t crc = (uint32_t)crc32(0, b.data(), size - 4);
    for (int i = 0; i < 4; i++)
        b[size - 4 + i] = (uint8_t)(crc >> (8 * i));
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
