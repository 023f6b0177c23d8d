#include "test_support.hpp"

#include "anim_io.h"

#include <catch2/catch.hpp>

#include <dirent.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <cstring>
#include <fstream>
#include <iterator>

namespace stmtest {

std::vector<uint8_t> read_file(const std::string &path)
{
    std::ifstream in(path, std::ios::binary);
    REQUIRE(in.good());
    return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
}


const std::vector<std::string> &dataset_names()
{
    static const std::vector<std::string> names = {"bone", "chicken", "cow", "horse-gallop",
                                                   "robot-dance", "samba", "vellum-cloth"};
    return names;
}

Animation load_dataset(const std::string &name, uint64_t max_frames)
{
    const std::string base = std::string(STM_SHARED_DATA_DIR) + "/" + name + "/" + name;
    char err[512] = "";
    Animation a;
    stm_aio_mesh mesh;
    std::memset(&mesh, 0, sizeof(mesh));
    INFO("loading " << base << ".obj");
    REQUIRE(stm_aio_read_obj((base + ".obj").c_str(), &mesh, err, sizeof(err)) ==
            STM_AIO_OK);
    a.cell_types.assign(mesh.cell_types, mesh.cell_types + mesh.num_cells);
    a.cell_offsets.assign(mesh.cell_offsets, mesh.cell_offsets + mesh.num_cells + 1);
    a.connectivity.assign(mesh.connectivity,
                          mesh.connectivity + mesh.cell_offsets[mesh.num_cells]);
    stm_aio_mesh_free(&mesh);

    stm_aio_reader *r = nullptr;
    INFO("loading " << base << ".pc2: " << err);
    REQUIRE(stm_aio_reader_open(&r, (base + ".pc2").c_str(), STM_AIO_FORMAT_PC2, err,
                                sizeof(err)) == STM_AIO_OK);
    a.num_vertices = stm_aio_reader_num_vertices(r);
    a.num_frames = stm_aio_reader_num_frames(r);
    if (max_frames && a.num_frames > max_frames)
        a.num_frames = max_frames;
    a.xyz.resize(a.num_frames * 3 * a.num_vertices);
    size_t got = 0;
    REQUIRE(stm_aio_reader_read(r, a.xyz.data(), a.num_frames, &got, err, sizeof(err)) ==
            STM_AIO_OK);
    REQUIRE(got == a.num_frames);
    stm_aio_reader_close(r);
    return a;
}

namespace {

// The linear cell of a quadratic type (0: not quadratic) and whether it has centre nodes.
uint8_t linear_of(uint8_t type)
{
    switch (type) {
    case STM_CELL_QUADRATIC_EDGE: return STM_CELL_LINE;
    case STM_CELL_QUADRATIC_TRIANGLE:
    case STM_CELL_BIQUADRATIC_TRIANGLE: return STM_CELL_TRIANGLE;
    case STM_CELL_QUADRATIC_QUAD:
    case STM_CELL_BIQUADRATIC_QUAD: return STM_CELL_QUAD;
    case STM_CELL_QUADRATIC_TETRA: return STM_CELL_TETRA;
    case STM_CELL_QUADRATIC_HEXAHEDRON:
    case STM_CELL_TRIQUADRATIC_HEXAHEDRON: return STM_CELL_HEXAHEDRON;
    case STM_CELL_QUADRATIC_WEDGE: return STM_CELL_WEDGE;
    case STM_CELL_QUADRATIC_PYRAMID: return STM_CELL_PYRAMID;
    default: return 0;
    }
}

// VTK's edge order of the linear cells (the order of their mid-edge nodes).
const std::vector<std::pair<int, int>> &vtk_edges(uint8_t linear)
{
    static const std::vector<std::pair<int, int>> line{{0, 1}}, tri{{0, 1}, {1, 2}, {2, 0}},
        quad{{0, 1}, {1, 2}, {2, 3}, {3, 0}},
        tet{{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}},
        hex{{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6}, {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}},
        wedge{{0, 1}, {1, 2}, {2, 0}, {3, 4}, {4, 5}, {5, 3}, {0, 3}, {1, 4}, {2, 5}},
        pyr{{0, 1}, {1, 2}, {2, 3}, {3, 0}, {0, 4}, {1, 4}, {2, 4}, {3, 4}};
    switch (linear) {
    case STM_CELL_LINE: return line;
    case STM_CELL_TRIANGLE: return tri;
    case STM_CELL_QUAD: return quad;
    case STM_CELL_TETRA: return tet;
    case STM_CELL_HEXAHEDRON: return hex;
    case STM_CELL_WEDGE: return wedge;
    default: return pyr;
    }
}

} // namespace

Animation make_fe_mesh(uint8_t type, uint32_t n, uint64_t frames)
{
    const uint8_t linear = linear_of(type) ? linear_of(type) : type;
    const int dim = linear == STM_CELL_LINE ? 1
                    : (linear == STM_CELL_TRIANGLE || linear == STM_CELL_QUAD) ? 2 : 3;
    const uint32_t m = n + 1;
    std::vector<double> pts; // rest positions
    auto grid = [&](uint32_t i, uint32_t j, uint32_t k) {
        return i + m * (dim > 1 ? j + m * (dim > 2 ? k : 0) : 0);
    };
    uint32_t corners = dim == 1 ? m : dim == 2 ? m * m : m * m * m;
    for (uint32_t id = 0; id < corners; id++) {
        uint32_t i = id % m, j = (id / m) % m, k = id / (m * m);
        pts.push_back(i / double(n));
        pts.push_back(dim > 1 ? j / double(n) : 0.0);
        pts.push_back(dim > 2 ? k / double(n) : 0.0);
    }
    auto add_point = [&](const std::vector<uint32_t> &of) {
        double c[3] = {0, 0, 0};
        for (uint32_t q : of)
            for (int a = 0; a < 3; a++)
                c[a] += pts[3 * q + a] / (double)of.size();
        pts.insert(pts.end(), c, c + 3);
        return (uint32_t)(pts.size() / 3 - 1);
    };
    // The linear cells, in VTK point order.
    std::vector<std::vector<uint32_t>> cells;
    for (uint32_t k = 0; k < (dim > 2 ? n : 1); k++)
        for (uint32_t j = 0; j < (dim > 1 ? n : 1); j++)
            for (uint32_t i = 0; i < n; i++) {
                uint32_t c[8] = {grid(i, j, k),         grid(i + 1, j, k),
                                 grid(i + 1, j + 1, k), grid(i, j + 1, k),
                                 grid(i, j, k + 1),     grid(i + 1, j, k + 1),
                                 grid(i + 1, j + 1, k + 1), grid(i, j + 1, k + 1)};
                switch (linear) {
                case STM_CELL_LINE: cells.push_back({c[0], c[1]}); break;
                case STM_CELL_TRIANGLE:
                    cells.push_back({c[0], c[1], c[2]});
                    cells.push_back({c[0], c[2], c[3]});
                    break;
                case STM_CELL_QUAD: cells.push_back({c[0], c[1], c[2], c[3]}); break;
                case STM_CELL_HEXAHEDRON: cells.push_back({c, c + 8}); break;
                case STM_CELL_WEDGE: // the base triangles' normals point away from the top
                    cells.push_back({c[0], c[2], c[1], c[4], c[6], c[5]});
                    cells.push_back({c[0], c[3], c[2], c[4], c[7], c[6]});
                    break;
                case STM_CELL_TETRA: { // Kuhn's 6 tetrahedra around the diagonal 0-6
                    static const int path[6][2] = {{1, 2}, {1, 5}, {3, 2}, {3, 7}, {4, 5}, {4, 7}};
                    for (const auto &pp : path) {
                        std::vector<uint32_t> t{c[0], c[pp[0]], c[pp[1]], c[6]};
                        double u[3], w[3], z[3];
                        for (int q = 0; q < 3; q++) {
                            u[q] = pts[3 * t[1] + q] - pts[3 * t[0] + q];
                            w[q] = pts[3 * t[2] + q] - pts[3 * t[0] + q];
                            z[q] = pts[3 * t[3] + q] - pts[3 * t[0] + q];
                        }
                        double det = (u[1] * w[2] - u[2] * w[1]) * z[0] +
                                     (u[2] * w[0] - u[0] * w[2]) * z[1] +
                                     (u[0] * w[1] - u[1] * w[0]) * z[2];
                        if (det < 0) // VTK's positive orientation
                            std::swap(t[1], t[2]);
                        cells.push_back(t);
                    }
                    break;
                }
                default: { // pyramids: each face of the cube to its centre, the base
                    // turned to face the apex (the cube's faces listed outward)
                    uint32_t centre = add_point({c, c + 8});
                    static const int face[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                                   {3, 7, 6, 2}, {0, 4, 7, 3}, {1, 2, 6, 5}};
                    for (const auto &f : face)
                        cells.push_back({c[f[0]], c[f[3]], c[f[2]], c[f[1]], centre});
                    break;
                }
                }
            }
    // The quadratic nodes, shared through maps from their corners.
    if (linear_of(type)) {
        std::map<std::vector<uint32_t>, uint32_t> shared;
        auto node = [&](std::vector<uint32_t> of) {
            std::vector<uint32_t> key = of;
            std::sort(key.begin(), key.end());
            auto it = shared.find(key);
            if (it != shared.end())
                return it->second;
            return shared[key] = add_point(of);
        };
        for (std::vector<uint32_t> &cell : cells) {
            std::vector<uint32_t> lin = cell;
            std::vector<uint32_t> mids;
            for (const auto &e : vtk_edges(linear))
                cell.push_back(node({lin[e.first], lin[e.second]}));
            if (type == STM_CELL_BIQUADRATIC_TRIANGLE || type == STM_CELL_BIQUADRATIC_QUAD)
                cell.push_back(node(lin));
            if (type == STM_CELL_TRIQUADRATIC_HEXAHEDRON) {
                static const int face[6][4] = {{0, 3, 7, 4}, {1, 2, 6, 5}, {0, 1, 5, 4},
                                               {3, 2, 6, 7}, {0, 1, 2, 3}, {4, 5, 6, 7}};
                for (const auto &f : face)
                    cell.push_back(node({lin[f[0]], lin[f[1]], lin[f[2]], lin[f[3]]}));
                cell.push_back(add_point(lin));
            }
        }
    }
    Animation a;
    a.num_vertices = (uint32_t)(pts.size() / 3);
    a.num_frames = frames;
    for (const std::vector<uint32_t> &cell : cells) {
        a.cell_types.push_back(type);
        a.connectivity.insert(a.connectivity.end(), cell.begin(), cell.end());
        a.cell_offsets.push_back((uint32_t)a.connectivity.size());
    }
    a.xyz.resize(frames * 3 * a.num_vertices);
    for (uint64_t f = 0; f < frames; f++) // a cantilever bending and twisting
        for (uint32_t v = 0; v < a.num_vertices; v++) {
            double x = pts[3 * v], y = pts[3 * v + 1], z = pts[3 * v + 2];
            double t = 0.4 * std::sin(0.3 * (double)f), bend = t * x * x, tw = 0.5 * t * x;
            float *p = &a.xyz[(f * a.num_vertices + v) * 3];
            p[0] = float(x - 0.3 * bend * z);
            p[1] = float(0.5 + (y - 0.5) * std::cos(tw) - (z - 0.5) * std::sin(tw));
            p[2] = float(0.5 + (y - 0.5) * std::sin(tw) + (z - 0.5) * std::cos(tw) + bend);
        }
    return a;
}

Animation make_wave(uint32_t nx, uint32_t ny, uint64_t frames)
{
    Animation a;
    a.num_vertices = nx * ny;
    a.num_frames = frames;
    for (uint32_t j = 0; j + 1 < ny; j++)
        for (uint32_t i = 0; i + 1 < nx; i++) {
            uint32_t v = j * nx + i;
            const uint32_t tri[6] = {v, v + 1, v + nx, v + 1, v + nx + 1, v + nx};
            for (int k = 0; k < 2; k++) {
                a.cell_types.push_back(STM_CELL_TRIANGLE);
                a.connectivity.insert(a.connectivity.end(), tri + 3 * k, tri + 3 * k + 3);
                a.cell_offsets.push_back((uint32_t)a.connectivity.size());
            }
        }
    a.xyz.resize(frames * 3 * a.num_vertices);
    for (uint64_t f = 0; f < frames; f++)
        for (uint32_t j = 0; j < ny; j++)
            for (uint32_t i = 0; i < nx; i++) {
                float *p = &a.xyz[(f * a.num_vertices + j * nx + i) * 3];
                double x = i / double(nx), y = j / double(ny), t = f / 10.0;
                p[0] = float(x + 0.1 * t);
                p[1] = float(y);
                p[2] = float(0.2 * std::sin(6 * x + t) * std::cos(3 * y - 0.5 * t));
            }
    return a;
}

int append_bytes(void *opaque, const void *data, size_t size)
{
    auto *out = static_cast<std::vector<uint8_t> *>(opaque);
    const auto *p = static_cast<const uint8_t *>(data);
    out->insert(out->end(), p, p + size);
    return 0;
}

void fix_header_crc(std::vector<uint8_t> &b)
{
    REQUIRE(b.size() >= 16);
    const uint32_t hsize = b[12] | b[13] << 8 | b[14] << 16 | (uint32_t)b[15] << 24;
    REQUIRE(hsize >= 20);
    REQUIRE(hsize <= b.size());
    const uint32_t crc = (uint32_t)crc32(0, b.data(), hsize - 4);
    for (int k = 0; k < 4; k++)
        b[hsize - 4 + k] = (uint8_t)(crc >> (8 * k));
}

void set_format_minor(std::vector<uint8_t> &b, uint8_t minor)
{
    REQUIRE(b.size() >= 16);
    b[10] = minor;
    fix_header_crc(b);
}

std::vector<uint8_t> encode(const Animation &a, const Params &params, size_t batch,
                            const std::vector<double> *times)
{
    std::vector<uint8_t> out;
    stm_encoder *enc = nullptr;
    REQUIRE(stm_encoder_create(&enc, nullptr) == STM_OK);
    // The tests of the paper's pipeline were written when its codec (1) and its
    // adaptive segmentation (mode 1) were the defaults; they keep them unless they
    // set the codec or the mode themselves.  Codec 3 tests set STM_PARAM_CODEC.
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_CODEC, 1) == STM_OK);
    REQUIRE(stm_encoder_set_param(enc, STM_PARAM_MODE, 1) == STM_OK);
    for (const auto &p : params) {
        INFO(stm_param_name(p.first) << " = " << p.second);
        REQUIRE(stm_encoder_set_param(enc, p.first, p.second) == STM_OK);
    }
    REQUIRE(stm_encoder_set_mesh(enc, a.num_vertices, a.cell_types.size(),
                                 a.cell_types.data(), a.cell_offsets.data(),
                                 a.connectivity.data()) == STM_OK);
    {
        stm_status opened = stm_encoder_open_callback(enc, append_bytes, &out);
        INFO(stm_encoder_error_detail(enc));
        REQUIRE(opened == STM_OK);
    }
    for (uint64_t f = 0; f < a.num_frames; f += batch) {
        size_t n = (size_t)std::min<uint64_t>(batch, a.num_frames - f);
        stm_status st = stm_encoder_push_frames(enc, a.frame(f), n,
                                                times ? times->data() + f : nullptr);
        INFO(stm_encoder_error_detail(enc));
        REQUIRE(st == STM_OK);
    }
    stm_status st = stm_encoder_finish(enc);
    INFO(stm_encoder_error_detail(enc));
    REQUIRE(st == STM_OK);
    REQUIRE(stm_encoder_bytes_written(enc) == out.size());
    stm_encoder_free(enc);
    return out;
}

std::vector<float> decode_all(const std::vector<uint8_t> &bytes)
{
    stm_decoder *dec = nullptr;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    stm_status st = stm_decoder_open_memory(dec, bytes.data(), bytes.size());
    INFO(stm_decoder_error_detail(dec));
    REQUIRE(st == STM_OK);
    std::vector<float> out(stm_decoder_num_frames(dec) * 3 * stm_decoder_num_vertices(dec));
    st = stm_decoder_read_frames(dec, 0, stm_decoder_num_frames(dec), out.data());
    INFO(stm_decoder_error_detail(dec));
    REQUIRE(st == STM_OK);
    stm_decoder_free(dec);
    return out;
}

double kg_error(const Animation &a, const std::vector<float> &decoded)
{
    REQUIRE(decoded.size() == a.xyz.size());
    double kg = -1;
    REQUIRE(stm_metric_kg_error(a.num_vertices, a.num_frames, a.xyz.data(), decoded.data(),
                                &kg) == STM_OK);
    return kg;
}

std::vector<std::string> partial_files(const std::string &path)
{
    const size_t slash = path.rfind('/');
    const std::string folder = slash == std::string::npos ? "." : path.substr(0, slash);
    const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
    std::vector<std::string> out;
    DIR *d = opendir(folder.c_str());
    if (!d)
        return out;
    while (const struct dirent *e = readdir(d)) {
        const std::string name = e->d_name;
        const std::string tail = ".partial";
        if (name.size() > base.size() + tail.size() && name.compare(0, base.size() + 1, base + ".") == 0 &&
            name.compare(name.size() - tail.size(), tail.size(), tail) == 0)
            out.push_back(slash == std::string::npos ? name : folder + "/" + name);
    }
    closedir(d);
    return out;
}

}  // namespace stmtest
