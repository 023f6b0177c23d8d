// formats.cpp - PC2, MDD, OBJ and OBJ-sequence reading and writing through the C
// helpers of anim_io/anim_io.h (the parsers of the stm tool), returning numpy arrays.
// Every parse and write runs with the GIL released; each call owns its C objects.
#include "common.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>

namespace pystm {

namespace {

constexpr size_t kErrSize = 512;

struct mesh_holder {
    stm_aio_mesh mesh{};
    ~mesh_holder() { stm_aio_mesh_free(&mesh); }
};

// (positions [V, 3] float32, types uint8, offsets uint32, connectivity uint32)
py::tuple mesh_to_python(const stm_aio_mesh &m)
{
    f32_array pos({static_cast<py::ssize_t>(m.num_vertices), py::ssize_t(3)});
    u8_array types(static_cast<py::ssize_t>(m.num_cells));
    u32_array offsets(static_cast<py::ssize_t>(m.num_cells + 1));
    size_t nconn = m.cell_offsets ? m.cell_offsets[m.num_cells] : 0;
    u32_array conn(static_cast<py::ssize_t>(nconn));
    if (m.num_vertices)
        std::copy(m.positions, m.positions + 3 * static_cast<size_t>(m.num_vertices),
                  pos.mutable_data());
    if (m.num_cells)
        std::copy(m.cell_types, m.cell_types + m.num_cells, types.mutable_data());
    if (m.cell_offsets)
        std::copy(m.cell_offsets, m.cell_offsets + m.num_cells + 1, offsets.mutable_data());
    else
        offsets.mutable_data()[0] = 0;
    if (nconn)
        std::copy(m.connectivity, m.connectivity + nconn, conn.mutable_data());
    return py::make_tuple(pos, types, offsets, conn);
}

py::tuple read_obj(const std::string &path)
{
    mesh_holder h;
    char err[kErrSize] = "";
    stm_aio_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_aio_read_obj(path.c_str(), &h.mesh, err, sizeof err);
    }
    if (st != STM_AIO_OK)
        raise_aio_status(st, "read_obj", err);
    return mesh_to_python(h.mesh);
}

py::tuple parse_obj(py::bytes text, const std::string &name)
{
    char *p = nullptr;
    Py_ssize_t n = 0;
    if (PyBytes_AsStringAndSize(text.ptr(), &p, &n) != 0)
        throw py::error_already_set();
    mesh_holder h;
    char err[kErrSize] = "";
    stm_aio_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_aio_parse_obj(p, static_cast<size_t>(n), name.c_str(), &h.mesh, err,
                               sizeof err);
    }
    if (st != STM_AIO_OK)
        raise_aio_status(st, "parse_obj", err);
    return mesh_to_python(h.mesh);
}

struct reader_deleter {
    void operator()(stm_aio_reader *r) const { stm_aio_reader_close(r); }
};

// Read frames [first, first + count) of an animation (count < 0: to the end): a dict
// with verts [n, V, 3], format, times (of those frames), has_times, num_frames (in the
// file), start, rate, and mesh (the tuple of mesh_to_python for OBJ sequences, else
// None).
py::dict read_animation(const std::string &path, int format, uint64_t first, int64_t count)
{
    char err[kErrSize] = "";
    stm_aio_reader *raw = nullptr;
    stm_aio_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_aio_reader_open(&raw, path.c_str(), static_cast<stm_aio_format>(format), err,
                                 sizeof err);
    }
    if (st != STM_AIO_OK)
        raise_aio_status(st, "open", err);
    std::unique_ptr<stm_aio_reader, reader_deleter> reader(raw);

    const uint32_t V = stm_aio_reader_num_vertices(raw);
    const uint64_t total = stm_aio_reader_num_frames(raw);
    if (first > total)
        throw py::index_error("first frame beyond the end of the animation");
    const uint64_t F = count < 0 ? total - first
                                 : std::min<uint64_t>(static_cast<uint64_t>(count), total - first);
    f32_array verts({static_cast<py::ssize_t>(F), static_cast<py::ssize_t>(V), py::ssize_t(3)});
    f64_array times(static_cast<py::ssize_t>(F));
    float *vp = verts.mutable_data();
    double *tp = times.mutable_data();
    uint64_t got = 0;
    {
        py::gil_scoped_release nogil;
        if (first > 0)
            st = stm_aio_reader_seek(raw, first, err, sizeof err);
        while (st == STM_AIO_OK && got < F) {
            size_t n = 0;
            st = stm_aio_reader_read(raw, vp + got * 3 * static_cast<size_t>(V),
                                     static_cast<size_t>(F - got), &n, err, sizeof err);
            if (st != STM_AIO_OK)
                break;
            if (n == 0) {
                st = STM_AIO_ERROR_FORMAT;
                snprintf(err, sizeof err, "%s: ends after %llu of %llu frames", path.c_str(),
                         static_cast<unsigned long long>(got),
                         static_cast<unsigned long long>(F));
                break;
            }
            got += n;
        }
        for (uint64_t f = 0; f < F; f++)
            tp[f] = stm_aio_reader_frame_time(raw, first + f);
    }
    if (st != STM_AIO_OK)
        raise_aio_status(st, "read", err);

    py::dict out;
    out["verts"] = verts;
    out["times"] = times;
    out["has_times"] = stm_aio_reader_has_times(raw) != 0;
    out["num_frames"] = total;
    switch (stm_aio_reader_format(raw)) {
    case STM_AIO_FORMAT_PC2: out["format"] = "pc2"; break;
    case STM_AIO_FORMAT_MDD: out["format"] = "mdd"; break;
    default: out["format"] = "obj-sequence"; break;
    }
    float start = 0, rate = 0;
    stm_aio_reader_pc2_timing(raw, &start, &rate);
    out["start"] = static_cast<double>(start);
    out["rate"] = static_cast<double>(rate);
    const stm_aio_mesh *mesh = stm_aio_reader_mesh(raw);
    out["mesh"] = mesh ? py::object(mesh_to_python(*mesh)) : py::object(py::none());
    return out;
}

void write_obj(const std::string &path, const f32_array &xyz,
               const std::optional<u8_array> &types, const u32_array &offsets,
               const u32_array &connectivity)
{
    if (xyz.ndim() != 2 || xyz.shape(1) != 3)
        throw py::value_error("verts must have shape [V, 3]");
    const uint32_t V = static_cast<uint32_t>(xyz.shape(0));
    size_t nc = check_cell_arrays(types, offsets, connectivity);
    const uint8_t *tp = types ? types->data() : nullptr;
    char err[kErrSize] = "";
    stm_aio_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_aio_write_obj(path.c_str(), V, xyz.data(), nc, nc ? tp : nullptr,
                               nc ? offsets.data() : nullptr,
                               nc ? connectivity.data() : nullptr, err, sizeof err);
    }
    if (st != STM_AIO_OK)
        raise_aio_status(st, "write_obj", err);
}

void write_pc2(const std::string &path, const f32_array &verts, double start, double rate)
{
    if (verts.ndim() != 3 || verts.shape(2) != 3)
        throw py::value_error("verts must have shape [F, V, 3]");
    const uint64_t F = static_cast<uint64_t>(verts.shape(0));
    const uint32_t V = static_cast<uint32_t>(verts.shape(1));
    char err[kErrSize] = "";
    stm_aio_status st;
    {
        py::gil_scoped_release nogil;
        stm_aio_pc2_writer *w = nullptr;
        // The writer takes doubles and refuses what float32 cannot hold, naming it.
        st = stm_aio_pc2_writer_open(&w, path.c_str(), V, F, start, rate, err, sizeof err);
        if (st == STM_AIO_OK) {
            st = stm_aio_pc2_writer_write(w, verts.data(), static_cast<size_t>(F), err,
                                          sizeof err);
            if (st == STM_AIO_OK)
                st = stm_aio_pc2_writer_close(w, err, sizeof err);
            else
                stm_aio_pc2_writer_abort(w);
        }
    }
    if (st != STM_AIO_OK)
        raise_aio_status(st, "write_pc2", err);
}

void write_mdd(const std::string &path, const f32_array &verts,
               const std::optional<f32_array> &times)
{
    if (verts.ndim() != 3 || verts.shape(2) != 3)
        throw py::value_error("verts must have shape [F, V, 3]");
    const uint64_t F = static_cast<uint64_t>(verts.shape(0));
    const uint32_t V = static_cast<uint32_t>(verts.shape(1));
    if (times && (times->ndim() != 1 || static_cast<uint64_t>(times->shape(0)) != F))
        throw py::value_error("times must have one value per frame");
    const float *tp = times ? times->data() : nullptr;
    char err[kErrSize] = "";
    stm_aio_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_aio_write_mdd(path.c_str(), V, F, verts.data(), tp, err, sizeof err);
    }
    if (st != STM_AIO_OK)
        raise_aio_status(st, "write_mdd", err);
}

void write_obj_sequence(const std::string &dir, const f32_array &verts,
                        const std::optional<u8_array> &types, const u32_array &offsets,
                        const u32_array &connectivity, uint64_t first_index)
{
    if (verts.ndim() != 3 || verts.shape(2) != 3)
        throw py::value_error("verts must have shape [F, V, 3]");
    const uint64_t F = static_cast<uint64_t>(verts.shape(0));
    const uint32_t V = static_cast<uint32_t>(verts.shape(1));
    size_t nc = check_cell_arrays(types, offsets, connectivity);
    const uint8_t *tp = types ? types->data() : nullptr;
    char err[kErrSize] = "";
    stm_aio_status st;
    {
        py::gil_scoped_release nogil;
        stm_aio_obj_dir_writer *w = nullptr;
        st = stm_aio_obj_dir_writer_open(&w, dir.c_str(), V, nc, nc ? tp : nullptr,
                                         nc ? offsets.data() : nullptr,
                                         nc ? connectivity.data() : nullptr, first_index, err,
                                         sizeof err);
        if (st == STM_AIO_OK) {
            st = stm_aio_obj_dir_writer_write(w, verts.data(), static_cast<size_t>(F), err,
                                              sizeof err);
            if (st == STM_AIO_OK)
                st = stm_aio_obj_dir_writer_close(w, err, sizeof err);
            else
                stm_aio_obj_dir_writer_abort(w);
        }
    }
    if (st != STM_AIO_OK)
        raise_aio_status(st, "write_obj_sequence", err);
}

} // namespace

void bind_formats(py::module_ &m)
{
    m.def("read_obj", &read_obj, py::arg("path"),
          "Read an OBJ mesh: (positions, types, offsets, connectivity).");
    m.def("parse_obj", &parse_obj, py::arg("text"), py::arg("name"),
          "Parse OBJ text: (positions, types, offsets, connectivity).");
    m.def("read_animation", &read_animation, py::arg("path"), py::arg("format"),
          py::arg("first"), py::arg("count"),
          "Read a PC2, MDD or OBJ-sequence animation into a dict.");
    m.def("write_obj", &write_obj, py::arg("path"), py::arg("verts"), py::arg("types"),
          py::arg("offsets"), py::arg("connectivity"), "Write one frame as OBJ.");
    m.def("write_mdd", &write_mdd, py::arg("path"), py::arg("verts"), py::arg("times"),
          "Write an MDD file (big-endian frame times then frames) via a temporary "
          "PATH.XXXXXXXX.partial.");
    m.def("write_pc2", &write_pc2, py::arg("path"), py::arg("verts"), py::arg("start"),
          py::arg("rate"), "Write frames as PC2.");
    m.def("write_obj_sequence", &write_obj_sequence, py::arg("dir"), py::arg("verts"),
          py::arg("types"), py::arg("offsets"), py::arg("connectivity"),
          py::arg("first_index"), "Write frames as a directory of OBJ files.");
    m.attr("AIO_FORMAT_AUTO") = static_cast<int>(STM_AIO_FORMAT_AUTO);
    m.attr("AIO_FORMAT_PC2") = static_cast<int>(STM_AIO_FORMAT_PC2);
    m.attr("AIO_FORMAT_MDD") = static_cast<int>(STM_AIO_FORMAT_MDD);
    m.attr("AIO_FORMAT_OBJ_SEQUENCE") = static_cast<int>(STM_AIO_FORMAT_OBJ_SEQUENCE);
}

} // namespace pystm
