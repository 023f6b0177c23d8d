// module.cpp - the pystm._core extension: versions, status codes, the encoder
// parameter table and the metrics of stm.h (Section 5.1 of the paper).  The encoder,
// decoder and exchange formats are bound in codec.cpp and formats.cpp.  This module is
// private: the pure-Python package pystm validates arguments and documents the API.
#include "common.hpp"

#include <cmath>

namespace pystm {

namespace {

py::object errors_module()
{
    // Imported lazily (pystm/__init__ imports _core first).
    return py::module_::import("pystm._errors");
}

[[noreturn]] void raise_from(const char *factory, int status, const std::string &context,
                             const std::string &detail)
{
    py::object exc = errors_module().attr(factory)(status, context, detail);
    PyErr_SetObject(reinterpret_cast<PyObject *>(Py_TYPE(exc.ptr())), exc.ptr());
    throw py::error_already_set();
}

// Frames of original and decoded animations: [F, V, 3] float32, same shape.
void check_pair(const f32_array &a, const f32_array &b, uint32_t &V, uint64_t &F)
{
    if (a.ndim() != 3 || a.shape(2) != 3)
        throw py::value_error("original must have shape [F, V, 3]");
    if (b.ndim() != 3 || b.shape(0) != a.shape(0) || b.shape(1) != a.shape(1) ||
        b.shape(2) != 3)
        throw py::value_error("decoded must have the shape of original");
    if (a.shape(1) > static_cast<py::ssize_t>(UINT32_MAX))
        throw py::value_error("too many vertices");
    V = static_cast<uint32_t>(a.shape(1));
    F = static_cast<uint64_t>(a.shape(0));
}

double kg_error(const f32_array &original, const f32_array &decoded)
{
    uint32_t V;
    uint64_t F;
    check_pair(original, decoded, V, F);
    double kg = 0;
    stm_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_metric_kg_error(V, F, original.data(), decoded.data(), &kg);
    }
    if (st != STM_OK)
        raise_status(st, "kg_error", "");
    return kg;
}

py::tuple max_error(const f32_array &original, const f32_array &decoded)
{
    uint32_t V;
    uint64_t F;
    check_pair(original, decoded, V, F);
    double err = 0, diag = 0;
    stm_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_metric_max_error(V, F, original.data(), decoded.data(), &err, &diag);
    }
    if (st != STM_OK)
        raise_status(st, "max_error", "");
    return py::make_tuple(err, diag);
}

// Motion error in percent; the references (one frame [V, 3] each) both or neither.
double motion_error(const f32_array &original, const f32_array &decoded,
                    const std::optional<f32_array> &reference,
                    const std::optional<f32_array> &decoded_reference)
{
    uint32_t V;
    uint64_t F;
    check_pair(original, decoded, V, F);
    if (reference.has_value() != decoded_reference.has_value())
        throw py::value_error("give both reference and decoded_reference, or neither");
    const float *r = nullptr, *dr = nullptr;
    if (reference) {
        const size_t n = 3 * static_cast<size_t>(V);
        if (static_cast<size_t>(reference->size()) != n ||
            static_cast<size_t>(decoded_reference->size()) != n)
            throw py::value_error("reference and decoded_reference must be one frame [V, 3]");
        r = reference->data();
        dr = decoded_reference->data();
    }
    double pct = 0;
    stm_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_metric_motion_error(V, F, original.data(), decoded.data(), r, dr, &pct);
    }
    if (st != STM_OK)
        raise_status(st, "motion_error", "");
    return pct;
}

py::tuple sted(const f32_array &original, const f32_array &decoded,
               const std::optional<u8_array> &types, const u32_array &offsets,
               const u32_array &connectivity)
{
    uint32_t V;
    uint64_t F;
    check_pair(original, decoded, V, F);
    size_t num_cells = check_cell_arrays(types, offsets, connectivity);
    const uint8_t *tp = types ? types->data() : nullptr;
    double s = 0, ss = 0, stt = 0;
    stm_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_metric_sted(V, F, original.data(), decoded.data(), num_cells, tp,
                             offsets.data(), connectivity.data(), nullptr, &s, &ss, &stt);
    }
    if (st != STM_OK)
        raise_status(st, "sted", "");
    return py::make_tuple(s, ss, stt);
}

// (mean, p95, max) in degrees and the counts (counted, degenerate, faceless).
py::tuple normal_error(const f32_array &original, const f32_array &decoded,
                       const std::optional<u8_array> &types, const u32_array &offsets,
                       const u32_array &connectivity)
{
    uint32_t V;
    uint64_t F;
    check_pair(original, decoded, V, F);
    size_t num_cells = check_cell_arrays(types, offsets, connectivity);
    const uint8_t *tp = types ? types->data() : nullptr;
    stm_normal_error e{};
    stm_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_metric_normal_error(V, F, original.data(), decoded.data(), num_cells, tp,
                                     offsets.data(), connectivity.data(), nullptr, &e);
    }
    if (st != STM_OK)
        raise_status(st, "normal_error", "");
    return py::make_tuple(e.mean_deg, e.p95_deg, e.max_deg, e.counted, e.degenerate,
                          e.faceless);
}

double bbox_diagonal(const f32_array &frames)
{
    if (frames.ndim() != 3 || frames.shape(2) != 3)
        throw py::value_error("frames must have shape [F, V, 3]");
    if (frames.shape(1) > static_cast<py::ssize_t>(UINT32_MAX))
        throw py::value_error("too many vertices");
    double diag = 0;
    stm_status st;
    {
        py::gil_scoped_release nogil;
        st = stm_metric_bbox_diagonal(static_cast<uint32_t>(frames.shape(1)),
                                      static_cast<uint64_t>(frames.shape(0)), frames.data(),
                                      &diag);
    }
    if (st != STM_OK)
        raise_status(st, "bbox_diagonal", "");
    return diag;
}

py::list param_table()
{
    // The stable parameters, enumerated by the library, so that a newer libstm brings
    // its new parameters and defaults without touching Python.
    py::list out;
    for (unsigned i = 0; i < stm_param_count(); i++) {
        const stm_param id = stm_param_at(i);
        double lo = 0, hi = 0, def = 0;
        if (stm_param_bounds(id, &lo, &hi, &def) != STM_OK)
            continue;
        out.append(py::make_tuple(static_cast<int>(id), stm_param_name(id), lo, hi, def));
    }
    return out;
}

// Names of the payload codecs and segmentation modes (stm_codec, stm_mode): id -> name.
py::dict codec_names()
{
    py::dict out;
    for (int id = 0; id < 256; id++)
        if (const char *name = stm_codec_name(static_cast<stm_codec>(id)))
            out[py::int_(id)] = name;
    return out;
}

py::dict mode_names()
{
    py::dict out;
    for (int id = 0; id < 256; id++)
        if (const char *name = stm_mode_name(static_cast<stm_mode>(id)))
            out[py::int_(id)] = name;
    return out;
}

// stm_probe of the first bytes of a stream: (status, format version).
py::tuple probe(const py::bytes &head)
{
    std::string s = head;
    unsigned version = 0;
    stm_status st = stm_probe(s.data(), s.size(), &version);
    return py::make_tuple(static_cast<int>(st), version);
}

} // namespace

void raise_status(int status, const std::string &context, const std::string &detail)
{
    raise_from("_from_status", status, context, detail);
}

void raise_aio_status(int status, const std::string &context, const std::string &message)
{
    raise_from("_from_aio_status", status, context, message);
}

} // namespace pystm

PYBIND11_MODULE(_core, m)
{
    using namespace pystm;
    m.doc() = "Private C extension of pystm (libstm bindings). Use the pystm package.";

    m.attr("VERSION_NUMBER") = static_cast<unsigned>(STM_VERSION_NUMBER);
    m.attr("FORMAT_VERSION_MAJOR") = STM_FORMAT_VERSION_MAJOR;
    m.attr("FORMAT_VERSION_MINOR") = STM_FORMAT_VERSION_MINOR;
    m.def("version_number", &stm_version_number,
          "Version of the linked libstm as major*10000 + minor*100 + patch.");
    m.def("version_string", &stm_version_string, "Version of the linked libstm, 'X.Y.Z'.");
    m.def(
        "status_string",
        [](int status) { return std::string(stm_status_string(static_cast<stm_status>(status))); },
        py::arg("status"), "English description of an stm_status.");
    m.def(
        "aio_status_string",
        [](int status) {
            return std::string(stm_aio_status_string(static_cast<stm_aio_status>(status)));
        },
        py::arg("status"), "English description of an stm_aio_status.");
    m.def("param_table", &param_table,
          "The encoder parameters: list of (id, name, min, max, default).");
    m.def("codec_names", &codec_names, "Payload codec names by id (stm_codec_name).");
    m.def("mode_names", &mode_names, "Segmentation mode names by id (stm_mode_name).");
    m.def("probe", &probe, py::arg("head"),
          "(status, format version) of a stream's first bytes (stm_probe).");
    m.attr("PROBE_BYTES") = STM_PROBE_BYTES;
    m.attr("STATUS_TARGET_MISSED") = static_cast<int>(STM_WARNING_TARGET_MISSED);
    m.attr("MISSED_KG") = STM_MISSED_KG;
    m.attr("MISSED_MOTION") = STM_MISSED_MOTION;
    m.attr("MISSED_BOUND") = STM_MISSED_BOUND;
    m.attr("MISSED_STED") = STM_MISSED_STED;
    m.attr("MISSED_NORMAL") = STM_MISSED_NORMAL;
    m.attr("MISSED_ARRAY") = STM_MISSED_ARRAY;
    m.attr("ARRAY_STATIC") = STM_ARRAY_STATIC;
    m.attr("ARRAY_MAX_COMPONENTS") = STM_ARRAY_MAX_COMPONENTS;
    m.attr("ARRAY_MAX_NAME") = STM_ARRAY_MAX_NAME;
    m.attr("MAX_ARRAYS") = STM_MAX_ARRAYS;
    m.attr("POINT_DATA") = static_cast<int>(STM_POINT_DATA);
    m.attr("CELL_DATA") = static_cast<int>(STM_CELL_DATA);
    m.def(
        "dtype_table",
        [] {
            // stm_dtype number -> (name, element bytes), from the linked library.
            py::dict out;
            for (int d = 1; d < 64; d++) {
                size_t size = stm_dtype_size(static_cast<stm_dtype>(d));
                if (size == 0)
                    continue;
                const char *name = stm_dtype_name(static_cast<stm_dtype>(d));
                out[py::int_(d)] = py::make_tuple(name ? py::object(py::str(name)) : py::none(),
                                                  size);
            }
            return out;
        },
        "The array dtypes of stm.h: {stm_dtype number: (name or None, element bytes)}.");
    m.def("bbox_diagonal", &bbox_diagonal, py::arg("frames"),
          "Bounding-box diagonal of every point of every frame (stm_metric_bbox_diagonal).");

    m.def("kg_error", &kg_error, py::arg("original"), py::arg("decoded"),
          "KG error in percent (stm_metric_kg_error).");
    m.def("motion_error", &motion_error, py::arg("original"), py::arg("decoded"),
          py::arg("reference"), py::arg("decoded_reference"),
          "Motion error in percent (stm_metric_motion_error).");
    m.def("max_error", &max_error, py::arg("original"), py::arg("decoded"),
          "(max abs coordinate error, bbox diagonal) (stm_metric_max_error).");
    m.def("sted", &sted, py::arg("original"), py::arg("decoded"), py::arg("types"),
          py::arg("offsets"), py::arg("connectivity"),
          "(sted, sted_s, sted_t) as fractions (stm_metric_sted).");
    m.def("normal_error", &normal_error, py::arg("original"), py::arg("decoded"),
          py::arg("types"), py::arg("offsets"), py::arg("connectivity"),
          "(mean, p95, max degrees, counted, degenerate, faceless) "
          "(stm_metric_normal_error).");
    m.def(
        "bpvf",
        [](uint64_t bytes, uint32_t V, uint64_t F) { return stm_metric_bpvf(bytes, V, F); },
        py::arg("bytes"), py::arg("num_vertices"), py::arg("num_frames"),
        "Bits per vertex per frame (stm_metric_bpvf).");

    bind_codec(m);
    bind_formats(m);
}
