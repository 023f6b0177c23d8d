#include "test_support.hpp"

#include "anim_io.h"

#include <catch2/catch.hpp>

#include <dirent.h>

#include <cmath>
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
    REQUIRE(stm_encoder_open_callback(enc, append_bytes, &out) == STM_OK);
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
