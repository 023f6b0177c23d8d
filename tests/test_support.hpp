// Shared helpers of the C API tests: loading the shared animations, encoding to
// memory, decoding, and the error measures the tests assert.
#pragma once

#include "stm.h"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace stmtest {

struct Animation {
    uint32_t num_vertices = 0;
    uint64_t num_frames = 0;
    std::vector<float> xyz;            // [F][V][3]
    std::vector<uint8_t> cell_types;
    std::vector<uint32_t> cell_offsets{0};
    std::vector<uint32_t> connectivity;
    const float *frame(uint64_t f) const { return xyz.data() + f * 3 * num_vertices; }
};

// Names of every data set in ../shared/data.
const std::vector<std::string> &dataset_names();
// Loads NAME.obj + NAME.pc2 from the shared data folder; at most max_frames frames
// (0 = all).  Fails the current test if the data is missing.
Animation load_dataset(const std::string &name, uint64_t max_frames = 0);

// A small synthetic animation: a grid of triangles bending and moving.
Animation make_wave(uint32_t nx, uint32_t ny, uint64_t frames);

// A bending finite-element mesh of n x n (x n) grid cells, all of one VTK cell type:
// a linear one (line, triangle, quad, tetra, hexahedron, wedge, pyramid) or a quadratic
// one of stm.h, whose mid-edge, face and volume nodes are shared between neighbouring
// cells as a finite-element mesh's are, in VTK point order.  Tetrahedra: 6 per grid
// cube; wedges: 2; pyramids: 6 around an added cube centre.
Animation make_fe_mesh(uint8_t type, uint32_t n, uint64_t frames);

using Params = std::vector<std::pair<stm_param, double>>;

// A stm_write_fn appending to the std::vector<uint8_t> that opaque points to.
int append_bytes(void *opaque, const void *data, size_t size);

// Encodes through the write callback into memory.  REQUIREs success.
std::vector<uint8_t> encode(const Animation &a, const Params &params,
                            size_t batch = 7, const std::vector<double> *times = nullptr);

// Decodes every frame of an in-memory stream.  REQUIREs success.
std::vector<float> decode_all(const std::vector<uint8_t> &bytes);

double kg_error(const Animation &a, const std::vector<float> &decoded);

// Rewrites the header's CRC after a deliberate change to the header, as a writer of
// such a header would have written it.
void fix_header_crc(std::vector<uint8_t> &bytes);

// Sets the header's format minor version (byte 10) and its CRC, as a writer of that
// version would have written them.
void set_format_minor(std::vector<uint8_t> &bytes, uint8_t minor);

// Every byte of a file.  REQUIREs that it can be read.
std::vector<uint8_t> read_file(const std::string &path);

// The temporary files of an encoder writing `path` that exist now: the names
// "PATH.XXXXXXXX.partial" of the path API (stm.h).
std::vector<std::string> partial_files(const std::string &path);

}  // namespace stmtest
