// The .stm container (docs/format.md): files cut short keep their complete segments,
// damaged bytes are reported as corruption, and foreign or newer streams are refused.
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

TEST_CASE("a stream cut at any byte keeps every complete segment", "[container]")
{
    Fixture fx;
    const size_t frame = 3 * fx.a.num_vertices;
    uint64_t best = 0;
    for (size_t cut = 0; cut < fx.bytes.size(); cut++) {
        Opened o = open(fx.bytes, cut);
        INFO("cut at " << cut << " of " << fx.bytes.size() << ": "
                       << stm_decoder_error_detail(o.dec));
        if (o.status != STM_OK) {
            // Only a stream without its header and connectivity cannot be opened.
            REQUIRE((o.status == STM_ERROR_TRUNCATED || o.status == STM_ERROR_CORRUPT));
            REQUIRE(best == 0);
        } else {
            REQUIRE(stm_decoder_is_truncated(o.dec) == 1);
            uint64_t n = stm_decoder_num_frames(o.dec);
            // More bytes never recover fewer frames; complete segments are whole.
            REQUIRE(n >= best);
            REQUIRE((n % 8 == 0 || n == fx.a.num_frames));
            best = n;
            if (n) {
                std::vector<float> out(n * frame);
                REQUIRE(stm_decoder_read_frames(o.dec, 0, n, out.data()) == STM_OK);
                REQUIRE(std::equal(out.begin(), out.end(), fx.all.begin()));
            }
        }
        stm_decoder_free(o.dec);
    }
    // Once the last segment is complete, every frame is recovered without the index.
    REQUIRE(best == fx.a.num_frames);
}

TEST_CASE("every single-byte change is harmless or reported", "[container]")
{
    Fixture fx;
    const size_t n = fx.all.size();
    int reported = 0, harmless = 0;
    for (size_t i = 0; i < fx.bytes.size(); i++) {
        std::vector<uint8_t> bad = fx.bytes;
        bad[i] ^= 0x5A;
        Opened o = open(bad, bad.size());
        INFO("byte " << i << ": " << stm_decoder_error_detail(o.dec));
        if (o.status != STM_OK) {
            REQUIRE((o.status == STM_ERROR_CORRUPT || o.status == STM_ERROR_UNSUPPORTED ||
                     o.status == STM_ERROR_TRUNCATED));
            reported++;
        } else {
            std::vector<float> out(n);
            uint64_t frames = stm_decoder_num_frames(o.dec);
            stm_status st = frames ? stm_decoder_read_frames(o.dec, 0, frames, out.data())
                                   : STM_OK;
            if (st == STM_OK) {
                // Decoded frames must be exactly the original ones.
                REQUIRE(frames <= fx.a.num_frames);
                REQUIRE(std::equal(out.begin(), out.begin() + frames * 3 * fx.a.num_vertices,
                                   fx.all.begin()));
                harmless++;
            } else {
                REQUIRE(st == STM_ERROR_CORRUPT);
                reported++;
            }
        }
        stm_decoder_free(o.dec);
    }
    INFO(reported << " reported, " << harmless << " harmless");
    REQUIRE(reported > 0);
}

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

TEST_CASE("a failing write callback gives an IO error", "[container]")
{
    Animation a = make_wave(6, 5, 30);
    struct Budget {
        size_t left;
    } budget{400};
    stm_encoder *enc;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 0) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_BLOCK_FRAMES, 8) == STM_OK);
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(), a.cell_types.data(),
                                 a.cell_offsets.data(), a.connectivity.data()) == STM_OK);
    auto write = [](void *o, const void *, size_t n) {
        auto *b = static_cast<Budget *>(o);
        if (n > b->left)
            return 1;
        b->left -= n;
        return 0;
    };
    stm_status st = stm_encoder_open_callback(enc, write, &budget);
    if (st == STM_OK)
        st = stm_encoder_push_frames(enc, a.xyz.data(), a.num_frames, nullptr);
    if (st == STM_OK)
        st = stm_encoder_finish(enc);
    REQUIRE(st == STM_ERROR_IO);
    REQUIRE(std::string(stm_encoder_error_detail(enc)).find("callback") != std::string::npos);
    // The encoder stays failed.
    REQUIRE(stm_encoder_finish(enc) == STM_ERROR_BAD_STATE);
    stm_encoder_free(enc);
}
