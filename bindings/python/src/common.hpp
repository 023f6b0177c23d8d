// common.hpp - shared helpers of the pystm._core extension: status-to-exception
// mapping, array aliases and the calls that release the GIL around C work.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "anim_io.h"
#include "stm.h"

namespace py = pybind11;

namespace pystm {

// Arrays handed to C must be C-contiguous and of the exact type: the Python layer
// converts once (numpy habits), so no forcecast here and no hidden second copy.
using f32_array = py::array_t<float, py::array::c_style>;
using f64_array = py::array_t<double, py::array::c_style>;
using u32_array = py::array_t<uint32_t, py::array::c_style>;
using u64_array = py::array_t<uint64_t, py::array::c_style>;
using u8_array = py::array_t<uint8_t, py::array::c_style>;

// Raise the pystm.STMError subclass matching an stm_status (GIL must be held).
// `context` names the failed operation; `detail` is the object's detail message.
[[noreturn]] void raise_status(int status, const std::string &context,
                               const std::string &detail);

// Same for the stm_aio_status of anim_io/anim_io.h, with its message buffer.
[[noreturn]] void raise_aio_status(int status, const std::string &context,
                                   const std::string &message);

// Check the VTK cell layout against the arrays' lengths, which C cannot see: offsets
// has num_cells + 1 entries from 0, never decreasing, its last within connectivity.
// Returns num_cells.
inline size_t check_cell_arrays(const std::optional<u8_array> &types,
                                const u32_array &offsets, const u32_array &connectivity)
{
    if (offsets.ndim() != 1 || offsets.size() < 1)
        throw py::value_error("offsets must be a 1-D array of num_cells + 1 entries");
    size_t num_cells = static_cast<size_t>(offsets.size() - 1);
    const uint32_t *o = offsets.data();
    if (o[0] != 0)
        throw py::value_error("offsets must start at 0");
    for (size_t c = 0; c < num_cells; c++)
        if (o[c + 1] < o[c])
            throw py::value_error("offsets must not decrease");
    if (static_cast<size_t>(o[num_cells]) > static_cast<size_t>(connectivity.size()))
        throw py::value_error("connectivity is shorter than offsets[-1]");
    if (types && static_cast<size_t>(types->size()) != num_cells)
        throw py::value_error("types must hold one entry per cell");
    return num_cells;
}

// An stm_error_stats as the tuple (kg_percent, max_error, motion_percent, sted,
// kg_num, kg_den, motion_num, motion_den, num_frames, missed, recorded) that
// pystm.ErrorStats is built from.
inline py::tuple error_stats_tuple(const stm_error_stats &s)
{
    return py::make_tuple(s.kg_percent, s.max_error, s.motion_percent, s.sted, s.kg_num,
                          s.kg_den, s.motion_num, s.motion_den, s.num_frames, s.missed,
                          s.recorded);
}

void bind_codec(py::module_ &m);
void bind_formats(py::module_ &m);

} // namespace pystm
