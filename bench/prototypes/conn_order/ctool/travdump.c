/* Reads triangles (0-based ids, "V T" then T lines) on stdin; prints the C traversal's
 * corder (new cell -> old cell), vorder and the stored triangles, and the encoding 2
 * and encoding 3 stream sizes. Links the repository's build/libstm/libstm.a. */
#include <stdio.h>
#include <stdlib.h>
#include "internal.h"
#include "mesh.h"
#include "coding/conn_codec.h"
#include "coding/conn_traversal.h"

int main(void)
{
    unsigned V, T, i;
    stm__mem mem;
    stm__cells in, out;
    uint32_t *vorder, *corder;
    char detail[256];
    stm__buf b2, b3;
    if (scanf("%u %u", &V, &T) != 2)
        return 1;
    stm__mem_init(&mem, NULL);
    in.num_vertices = V;
    in.num_cells = T;
    in.types = malloc(T);
    in.offsets = malloc(sizeof(uint32_t) * (T + 1));
    in.points = malloc(sizeof(uint32_t) * 3 * T);
    for (i = 0; i < T; i++) {
        in.types[i] = 5;
        in.offsets[i] = 3 * i;
        if (scanf("%u %u %u", &in.points[3 * i], &in.points[3 * i + 1], &in.points[3 * i + 2]) != 3)
            return 1;
    }
    in.offsets[T] = 3 * T;
    stm__buf_init(&b2, &mem);
    stm__buf_init(&b3, &mem);
    if (stm__conn_encode(&mem, &in, &b2, detail) != STM_OK)
        return 2;
    if (stm__conn_trav_encode(&mem, &in, &b3, detail) != STM_OK)
        fprintf(stderr, "enc3 on input order not applicable\n");
    fprintf(stderr, "enc2 %zu B enc3(input order) %zu B\n", b2.size, b3.size);
    if (stm__conn_trav_order(&mem, &in, &out, &vorder, &corder, detail) != STM_OK)
        return 3;
    printf("%zu %zu\n", b2.size, b3.size);
    for (i = 0; i < T; i++)
        printf("%u %u %u %u\n", corder[i], out.points[3 * i], out.points[3 * i + 1], out.points[3 * i + 2]);
    for (i = 0; i < V; i++)
        printf("%u\n", vorder[i]);
    {
        stm__buf b3r;
        stm__buf_init(&b3r, &mem);
        if (stm__conn_trav_encode(&mem, &out, &b3r, detail) == STM_OK)
            fprintf(stderr, "enc3(traversal order) %zu B\n", b3r.size);
        printf("%zu\n", b3r.size);
    }
    return 0;
}
