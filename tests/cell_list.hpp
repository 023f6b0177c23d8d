// A mesh's cells as three growable arrays, for the tests of the connectivity coders
// (test_conn_codec.cpp, test_conn_traversal.cpp, test_conn_order.cpp): built cell by
// cell or from an Animation, and handed to the internal coders as stm__cells.
#ifndef STM_TESTS_CELL_LIST_HPP
#define STM_TESTS_CELL_LIST_HPP

extern "C" {
#include "mesh.h"
}

#include "test_support.hpp"

#include <cstdint>
#include <vector>

namespace stmtest {

struct CellList {
    uint32_t num_vertices = 1;
    std::vector<uint8_t> types;
    std::vector<uint32_t> offsets{0};
    std::vector<uint32_t> points;
    void add(uint8_t type, const std::vector<uint32_t> &ids)
    {
        types.push_back(type);
        points.insert(points.end(), ids.begin(), ids.end());
        offsets.push_back((uint32_t)points.size());
    }
    void tri(uint32_t a, uint32_t b, uint32_t c) { add(STM_CELL_TRIANGLE, {a, b, c}); }
    // A view of the arrays (valid while this object is unchanged).
    stm__cells cells() const
    {
        stm__cells c;
        c.num_vertices = num_vertices;
        c.num_cells = types.size();
        c.types = const_cast<uint8_t *>(types.data());
        c.offsets = const_cast<uint32_t *>(offsets.data());
        c.points = const_cast<uint32_t *>(points.data());
        return c;
    }
};

// The cells of an animation.
inline CellList cells_of(const Animation &a)
{
    CellList m;
    m.num_vertices = a.num_vertices;
    m.types = a.cell_types;
    m.offsets = a.cell_offsets;
    m.points = a.connectivity;
    return m;
}

} // namespace stmtest

#endif
