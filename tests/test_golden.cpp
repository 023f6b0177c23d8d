// The golden files of tests/data/ (written by tests/make_test_files.c, listed with what
// reading them must give in tests/data/expected.txt): files this version wrote keep
// decoding within their error bound, and damaged or foreign files keep failing with
// the same named status.
#include "stm.h"

#include "golden_source.h"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Expected {
    std::string file, open_status, read_status, source, max_kg;
    std::string max_abs; // optional 8th column: bound of every coordinate's error
    uint64_t frames = 0;
    int truncated = 0;
};

// `sub` is "" for the files this version writes, "/compat" for files written by
// earlier versions (format 1.0 before codec 3), which are never regenerated.
std::vector<Expected> read_manifest(const std::string &sub)
{
    std::ifstream in(std::string(STM_TEST_DATA_DIR) + sub + "/expected.txt");
    REQUIRE(in.good());
    std::vector<Expected> all;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#')
            continue;
        std::istringstream fields(line);
        Expected e;
        fields >> e.file >> e.open_status >> e.read_status >> e.frames >> e.truncated >>
            e.source >> e.max_kg;
        INFO(line);
        REQUIRE(!fields.fail());
        fields >> e.max_abs;
        e.file = sub.empty() ? e.file : sub.substr(1) + "/" + e.file;
        all.push_back(e);
    }
    return all;
}

std::string status_name(stm_status st)
{
    switch (st) {
    case STM_OK: return "OK";
    case STM_ERROR_INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case STM_ERROR_OUT_OF_MEMORY: return "OUT_OF_MEMORY";
    case STM_ERROR_IO: return "IO";
    case STM_ERROR_CORRUPT: return "CORRUPT";
    case STM_ERROR_TRUNCATED: return "TRUNCATED";
    case STM_ERROR_UNSUPPORTED: return "UNSUPPORTED";
    case STM_ERROR_BAD_STATE: return "BAD_STATE";
    case STM_ERROR_NUMERIC: return "NUMERIC";
    }
    return "unknown";
}

// Triangles as a sorted list, each rotated so that its smallest id comes first (its
// orientation kept).
std::vector<std::array<uint32_t, 3>> canonical_triangles(const std::vector<uint32_t> &t)
{
    std::vector<std::array<uint32_t, 3>> out;
    for (size_t i = 0; i + 2 < t.size(); i += 3) {
        std::array<uint32_t, 3> a = {t[i], t[i + 1], t[i + 2]};
        while (a[0] > a[1] || a[0] > a[2])
            a = {a[1], a[2], a[0]};
        out.push_back(a);
    }
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace

TEST_CASE("golden files decode within their bound or fail with their status", "[golden]")
{
    std::vector<Expected> all = read_manifest("");
    REQUIRE(all.size() >= 20);
    for (const Expected &e : read_manifest("/compat"))
        all.push_back(e);
    int good = 0, bad = 0;
    for (const Expected &e : all) {
        const std::string path = std::string(STM_TEST_DATA_DIR) + "/" + e.file;
        INFO(e.file);
        // Both ways in: from memory and from the file.
        for (int from_file = 0; from_file < 2; from_file++) {
            std::vector<uint8_t> bytes = stmtest::read_file(path);
            stm_decoder *dec = nullptr;
            REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
            stm_status st = from_file ? stm_decoder_open_file(dec, path.c_str())
                                      : stm_decoder_open_memory(dec, bytes.data(), bytes.size());
            INFO((from_file ? "open_file: " : "open_memory: ")
                 << stm_decoder_error_detail(dec));
            REQUIRE(status_name(st) == e.open_status);
            if (st != STM_OK) {
                REQUIRE(std::string(stm_decoder_error_detail(dec)) != "");
                stm_decoder_free(dec);
                bad += from_file;
                continue;
            }
            REQUIRE(stm_decoder_num_frames(dec) == e.frames);
            REQUIRE(stm_decoder_is_truncated(dec) == e.truncated);
            if (e.source != "-" && e.frames) {
                // The times: 0, 1, 2, ... (a progression in 1.6 files), or those of the
                // list file, exactly.
                std::vector<double> times(e.frames);
                REQUIRE(stm_decoder_get_times(dec, times.data()) == STM_OK);
                const bool list = e.file.find("times-list") != std::string::npos;
                for (size_t f = 0; f < e.frames; f++)
                    REQUIRE(times[f] == (list ? (double)f + (double)(f * f) / 64.0
                                              : (double)f));
            }
            const uint32_t V = stm_decoder_num_vertices(dec);
            std::vector<float> out(3 * (size_t)V * e.frames);
            if (e.frames) {
                st = stm_decoder_read_frames(dec, 0, e.frames, out.data());
                INFO(stm_decoder_error_detail(dec));
                REQUIRE(status_name(st) == e.read_status);
                if (st != STM_OK)
                    REQUIRE(std::string(stm_decoder_error_detail(dec)) != "");
            }
            if (e.source != "-") {
                unsigned nx = 0, ny = 0, nf = 0;
                REQUIRE(std::sscanf(e.source.c_str(), "wave-%u-%u-%u", &nx, &ny, &nf) == 3);
                REQUIRE(V == nx * ny);
                std::vector<float> src(3 * (size_t)V * nf);
                golden_wave_frames(nx, ny, nf, src.data());
                src.resize(out.size()); // a cut file holds the first frames only
                // A reordered file (STM_PARAM_REORDER 2) holds the vertices in its own
                // order and the input ids as stm_original_point_ids: back to input order.
                uint32_t ids_index = 0;
                std::vector<uint32_t> ids;
                if (stm_decoder_find_array(dec, "stm_original_point_ids", STM_POINT_DATA,
                                           &ids_index) == STM_OK) {
                    stm_array_info info;
                    REQUIRE(stm_decoder_array_info(dec, ids_index, &info) == STM_OK);
                    REQUIRE(info.dtype == STM_DTYPE_UINT32);
                    REQUIRE(info.components == 1);
                    ids.resize(V);
                    REQUIRE(stm_decoder_read_array(dec, ids_index, 0, 1, ids.data()) ==
                            STM_OK);
                    std::vector<char> seen(V, 0);
                    for (uint32_t id : ids) {
                        REQUIRE(id < V);
                        REQUIRE(!seen[id]);
                        seen[id] = 1;
                    }
                    std::vector<float> in_order(out.size());
                    for (size_t f = 0; f < e.frames; f++)
                        for (uint32_t v = 0; v < V; v++)
                            for (int k = 0; k < 3; k++)
                                in_order[(f * V + ids[v]) * 3 + k] = out[(f * V + v) * 3 + k];
                    out.swap(in_order);
                }
                double kg = -1;
                REQUIRE(stm_metric_kg_error(V, e.frames, src.data(), out.data(), &kg) ==
                        STM_OK);
                INFO("KG " << kg << " % (bound " << e.max_kg << ")");
                if (e.max_kg != "-")
                    REQUIRE(kg <= std::stod(e.max_kg));
                if (!e.max_abs.empty()) {
                    // The error-bounded mode: every coordinate, no slack.
                    const double bound = std::stod(e.max_abs);
                    for (size_t i = 0; i < out.size(); i++)
                        REQUIRE(std::fabs((double)src[i] - (double)out[i]) <= bound);
                }
                // The cells come back as they were written.
                std::vector<uint32_t> tris(3 * golden_wave_triangles(nx, ny, nullptr));
                golden_wave_triangles(nx, ny, tris.data());
                std::vector<uint32_t> conn(stm_decoder_connectivity_size(dec));
                REQUIRE(stm_decoder_get_cells(dec, nullptr, nullptr, conn.data()) == STM_OK);
                if (e.file.find("model1") != std::string::npos) {
                    // Format 1.8: codec 3 with its entropy model 1 (the model byte is
                    // checked by test_traj's file-level case).
                    REQUIRE(stm_decoder_format_version(dec) == 256 + 8);
                }
                if (e.file.find("conn4") != std::string::npos) {
                    // Format 1.7: the CONN chunk (24-byte chunk header, then its u32
                    // encoding) is encoding 4, the order-keeping traversal.
                    REQUIRE(stm_decoder_format_version(dec) == 256 + 7);
                    const char tag[4] = {'C', 'O', 'N', 'N'};
                    auto at = std::search(bytes.begin(), bytes.end(), tag, tag + 4);
                    REQUIRE(bytes.end() - at >= 28);
                    REQUIRE(at[24] == 4);
                    REQUIRE(at[25] == 0);
                }
                if (ids.empty()) {
                    REQUIRE(conn == tris);
                } else {
                    // Reordered: the same triangles, each with its orientation, in
                    // another order and numbering.
                    REQUIRE(stm_decoder_format_version(dec) >= 256 + 4); // format 1.4: CONN encoding 3
                    REQUIRE(conn.size() == tris.size());
                    for (uint32_t &id : conn)
                        id = ids[id];
                    REQUIRE(canonical_triangles(conn) == canonical_triangles(tris));
                }
                good += from_file;
            }
            stm_decoder_free(dec);
        }
    }
    INFO(good << " good, " << bad << " bad files");
    REQUIRE(good >= 5);
    REQUIRE(bad >= 10);
}
