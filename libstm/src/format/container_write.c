/*
 * container_write.c - writing the .stm container (docs/format.md), strictly forward.
 */
#include "format/container.h"
#include "coding/conn_codec.h"
#include "coding/conn_order.h"
#include "coding/conn_traversal.h"
#include "coding/zlib_codec.h"

#include <math.h>

stm_status stm__write_header(stm__sink *sink, uint32_t num_vertices,
                             const stm__cells *cells, const stm__params *params,
                             unsigned format_minor, char *detail)
{
    /* Every parameter of formats 1.0 and 1.1 but the thread count, which does not
     * change the output (so that files encoded with any number of threads are
     * identical); later parameters only when they are not at their default, so that a
     * file that does not use them has the bytes it always had (docs/format.md). */
    uint8_t h[STM__HEADER_FIXED + 16 * STM__NUM_PARAMS];
    uint32_t size;
    int i, n = 0;
    memset(h, 0, sizeof(h));
    memcpy(h, STM__MAGIC, STM__MAGIC_SIZE);
    stm__put_u16(h + 8, STM_FORMAT_VERSION_MAJOR);
    stm__put_u16(h + 10, (uint16_t)format_minor);
    stm__put_u32(h + 16, 0);
    stm__put_u32(h + 20, num_vertices);
    stm__put_u64(h + 24, cells->num_cells);
    stm__put_u64(h + 32, cells->num_cells ? cells->offsets[cells->num_cells] : 0);
    for (i = 0; i < STM__NUM_PARAMS; i++) {
        const stm__param_info *info = &stm__param_table[i];
        uint8_t *p = h + 44 + 16 * n;
        if (info->record == STM__RECORD_NEVER ||
            (info->record == STM__RECORD_IF_SET && params->value[i] == info->default_value))
            continue;
        n++;
        stm__put_u32(p, (uint32_t)info->id);
        stm__put_u32(p + 4, 0);
        stm__put_f64(p + 8, params->value[i]);
    }
    size = (uint32_t)(STM__HEADER_FIXED + 16 * n);
    stm__put_u32(h + 12, size);
    stm__put_u32(h + 40, (uint32_t)n);
    stm__put_u32(h + size - 4, stm__crc32(0, h, size - 4));
    return stm__sink_write(sink, h, size, detail);
}

stm_status stm__write_chunk(stm__sink *sink, uint32_t tag, const void *const *parts,
                            const size_t *sizes, size_t num_parts, char *detail)
{
    uint8_t h[STM__CHUNK_HEADER];
    uint64_t body = 0;
    uint32_t crc = 0;
    size_t i;
    stm_status st;
    for (i = 0; i < num_parts; i++) {
        body += sizes[i];
        crc = stm__crc32(crc, parts[i], sizes[i]);
    }
    stm__put_u32(h, tag);
    stm__put_u32(h + 4, 0);
    stm__put_u64(h + 8, body);
    stm__put_u32(h + 16, crc);
    stm__put_u32(h + 20, stm__crc32(0, h, 20));
    st = stm__sink_write(sink, h, sizeof(h), detail);
    for (i = 0; st == STM_OK && i < num_parts; i++)
        st = stm__sink_write(sink, parts[i], sizes[i], detail);
    return st;
}

/* A reader believes at most 1024 raw bytes (5 per cell, 4 per point id) per coded byte
 * of encodings 2 to 4, plus 4096 (docs/format.md). */
static int conn_too_dense(const stm__cells *cells, size_t coded)
{
    size_t n = cells->num_cells;
    return 5 * (uint64_t)n + 4 * (uint64_t)(n ? cells->offsets[n] : 0) >
           1024 * (uint64_t)coded + 4096;
}

/* The stream of a range-coded encoding (2: conn_codec.h, 3: conn_traversal.h,
 * 4: conn_order.h) into `out`; STM_ERROR_NUMERIC (out emptied) when the encoding does
 * not apply or its stream is denser than a reader believes. */
static stm_status encode_stream(uint32_t encoding, const stm__mem *mem, const stm__cells *cells,
                                stm__buf *out, char *detail)
{
    stm_status st = encoding == 2   ? stm__conn_encode(mem, cells, out, detail)
                    : encoding == 3 ? stm__conn_trav_encode(mem, cells, out, detail)
                                    : stm__conn_order_encode(mem, cells, out, detail);
    if (st == STM_OK && conn_too_dense(cells, out->size))
        st = STM_ERROR_NUMERIC;
    if (st != STM_OK)
        out->size = 0;
    return st;
}

/* A CONN chunk of encoding 2, 3 or 4: u32 encoding, u32 0, u64 stream bytes, stream. */
static stm_status write_conn_stream(stm__sink *sink, uint32_t encoding, const stm__buf *stream,
                                    char *detail)
{
    uint8_t head[16];
    const void *parts[2];
    size_t sizes[2];
    stm__put_u32(head, encoding);
    stm__put_u32(head + 4, 0);
    stm__put_u64(head + 8, stream->size);
    parts[0] = head;
    sizes[0] = sizeof(head);
    parts[1] = stream->data;
    sizes[1] = stream->size;
    return stm__write_chunk(sink, STM__TAG_CONN, parts, sizes, 2, detail);
}

/* CONN encoding 1: the raw cell arrays, deflated. */
static stm_status write_conn_zlib(stm__sink *sink, const stm__mem *mem, const stm__cells *cells,
                                  int level, char *detail)
{
    size_t n = cells->num_cells, total = n ? cells->offsets[n] : 0, raw_size, c;
    stm__buf raw, out;
    uint8_t head[16];
    stm_status st;
    const void *parts[2];
    size_t sizes[2];
    stm__buf_init(&raw, mem);
    stm__buf_init(&out, mem);
    raw_size = 5 * n + 4 * total;
    if (!stm__buf_reserve(&raw, raw_size + 1)) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
        goto done;
    }
    stm__buf_append(&raw, cells->types, n);
    for (c = 0; c < n; c++)
        stm__buf_put_u32(&raw, cells->offsets[c + 1] - cells->offsets[c]);
    for (c = 0; c < total; c++)
        stm__buf_put_u32(&raw, cells->points[c]);
    st = stm__deflate_all(mem, &out, raw.data, raw.size, level);
    if (st != STM_OK) {
        st = stm__fail(detail, st, "compressing the connectivity failed");
        goto done;
    }
    stm__put_u32(head, 1);
    stm__put_u32(head + 4, 0);
    stm__put_u64(head + 8, raw_size);
    parts[0] = head;
    sizes[0] = sizeof(head);
    parts[1] = out.data;
    sizes[1] = out.size;
    st = stm__write_chunk(sink, STM__TAG_CONN, parts, sizes, 2, detail);
done:
    stm__buf_free(&raw);
    stm__buf_free(&out);
    return st;
}

stm_status stm__conn_plan_make(const stm__mem *mem, const stm__cells *cells, int traversal,
                               int coded, stm__conn_plan *plan, char *detail)
{
    stm__buf four;
    stm_status st;
    plan->encoding = 1;
    stm__buf_init(&plan->stream, mem);
    if (traversal) {
        st = encode_stream(3, mem, cells, &plan->stream, detail);
        if (st == STM_OK)
            plan->encoding = 3;
        if (st != STM_ERROR_NUMERIC)
            goto done;
    }
    if (!coded)
        return STM_OK;
    st = encode_stream(2, mem, cells, &plan->stream, detail);
    if (st == STM_OK)
        plan->encoding = 2;
    else if (st != STM_ERROR_NUMERIC)
        goto done;
    /* Encoding 4 keeps the order at about 2-6 bits per triangle less than encoding 2 on
     * the shared meshes (docs/connectivity.md), but may lose on a mesh without
     * locality: the shorter stream is written. */
    stm__buf_init(&four, mem);
    st = encode_stream(4, mem, cells, &four, detail);
    if (st == STM_OK && (plan->encoding != 2 || four.size < plan->stream.size)) {
        stm__buf_free(&plan->stream);
        plan->stream = four;
        plan->encoding = 4;
    } else {
        stm__buf_free(&four);
    }
    if (st == STM_ERROR_NUMERIC)
        st = STM_OK;
done:
    if (st != STM_OK)
        stm__conn_plan_free(plan);
    return st;
}

unsigned stm__conn_plan_minor(const stm__conn_plan *plan)
{
    return plan->encoding == 4 ? 7 : 6;
}

stm_status stm__write_conn_plan(stm__sink *sink, const stm__mem *mem, const stm__cells *cells,
                                const stm__conn_plan *plan, int level, char *detail)
{
    if (plan->encoding == 1)
        return write_conn_zlib(sink, mem, cells, level, detail);
    return write_conn_stream(sink, plan->encoding, &plan->stream, detail);
}

void stm__conn_plan_free(stm__conn_plan *plan)
{
    stm__buf_free(&plan->stream);
    plan->encoding = 1;
}

stm_status stm__write_conn(stm__sink *sink, const stm__mem *mem, const stm__cells *cells,
                           int level, int coded, char *detail)
{
    if (coded) {
        stm__buf out;
        stm_status st;
        stm__buf_init(&out, mem);
        st = encode_stream(2, mem, cells, &out, detail);
        if (st == STM_OK)
            st = write_conn_stream(sink, 2, &out, detail);
        stm__buf_free(&out);
        if (st != STM_ERROR_NUMERIC)
            return st;
    }
    return write_conn_zlib(sink, mem, cells, level, detail);
}

/* Format 1.6's times block of a SEGM (or REFS) chunk and of the INDX chunk
 * (docs/format.md): `u32 times encoding`, `u32 0`, then encoding 1's `f64 first`,
 * `f64 step` when `allow_progression` and the n times are a progression
 * (stm__times_progression), else encoding 0's `f64[n]` list: 24 bytes or 8 + 8 * n,
 * into space the caller has reserved. */
static void put_times(stm__buf *b, const double *times, uint64_t n, int allow_progression)
{
    double first = 0, step = 0;
    uint64_t i;
    int prog = allow_progression && stm__times_progression(times, n, &first, &step);
    stm__buf_put_u32(b, prog ? 1 : 0);
    stm__buf_put_u32(b, 0);
    if (prog) {
        stm__buf_put_f64(b, first);
        stm__buf_put_f64(b, step);
    } else {
        for (i = 0; i < n; i++)
            stm__buf_put_f64(b, times[i]);
    }
}

static stm_status write_segment_chunk(stm__sink *sink, uint32_t tag, const stm__mem *mem,
                                      const stm__segment *seg, const double *times,
                                      uint32_t num_vertices, const uint32_t *labels,
                                      int level, const uint8_t *payload, size_t payload_size,
                                      char *detail)
{
    stm__buf head, lab, tail;
    stm_status st = STM_OK;
    uint32_t i;
    const void *parts[4];
    size_t sizes[4];
    stm__buf_init(&head, mem);
    stm__buf_init(&lab, mem);
    stm__buf_init(&tail, mem);
    if (!stm__buf_reserve(&head, STM__SEGM_FIXED + 8 + 8 * (size_t)seg->num_frames +
                                     8 * (size_t)seg->num_groups + 16)) {
        st = STM_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    stm__buf_put_u32(&head, seg->index);
    stm__buf_put_u32(&head, seg->codec);
    stm__buf_put_u64(&head, seg->first_frame);
    stm__buf_put_u32(&head, seg->num_frames);
    stm__buf_put_u32(&head, seg->seg_case);
    stm__buf_put_u32(&head, seg->num_groups);
    stm__buf_put_u32(&head, seg->quant_bits);
    /* Format 1.6: a progression only when the payload is large enough for a reader
     * to accept it (docs/format.md). */
    put_times(&head, times, seg->num_frames,
              (uint64_t)seg->num_frames <=
                  (uint64_t)STM__TIMES_PER_BYTE * payload_size + STM__TIMES_SLACK);
    for (i = 0; i < seg->num_groups; i++) {
        stm__buf_put_u32(&head, seg->groups[i].num_vertices);
        stm__buf_put_u32(&head, seg->groups[i].components);
    }
    if (seg->num_groups > 1) {
        stm__buf raw;
        stm__buf_init(&raw, mem);
        if (!stm__buf_reserve(&raw, 2 * (size_t)num_vertices)) {
            st = STM_ERROR_OUT_OF_MEMORY;
            goto done;
        }
        for (i = 0; i < num_vertices; i++) {
            uint8_t *p = stm__buf_append(&raw, NULL, 2);
            stm__put_u16(p, (uint16_t)labels[i]);
        }
        st = stm__deflate_all(mem, &lab, raw.data, raw.size, level);
        stm__buf_free(&raw);
        if (st != STM_OK)
            goto done;
    }
    stm__buf_put_u32(&head, seg->num_groups > 1 ? 1 : 0);
    stm__buf_put_u32(&head, seg->record.present ? 1 : 0); /* extension flags */
    stm__buf_put_u64(&head, lab.size);
    if (!stm__buf_reserve(&tail, 4 + STM__SEGM_RECORD_SIZE + 16)) {
        st = STM_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    if (seg->record.present) {
        /* Format 1.2: the segment record, between the labels and the payload. */
        const stm__segment_record *r = &seg->record;
        stm__buf_put_u32(&tail, STM__SEGM_RECORD_SIZE);
        stm__buf_put_u32(&tail, r->placement);
        for (i = 0; i < 3; i++)
            stm__buf_put_f64(&tail, r->origin[i]);
        stm__buf_put_u32(&tail, r->missed);
        stm__buf_put_u32(&tail, 0);
        stm__buf_put_f64(&tail, r->kg_num);
        stm__buf_put_f64(&tail, r->kg_den);
        stm__buf_put_f64(&tail, r->max_error);
        stm__buf_put_f64(&tail, r->motion_num);
        stm__buf_put_f64(&tail, r->motion_den);
        stm__buf_put_f64(&tail, r->sted);
    }
    if (!stm__buf_put_u64(&tail, seg->payload_raw_size) ||
        !stm__buf_put_u64(&tail, payload_size)) {
        st = STM_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    parts[0] = head.data;
    sizes[0] = head.size;
    parts[1] = lab.data;
    sizes[1] = lab.size;
    parts[2] = tail.data;
    sizes[2] = tail.size;
    parts[3] = payload;
    sizes[3] = payload_size;
    st = stm__write_chunk(sink, tag, parts, sizes, 4, detail);
    stm__buf_free(&head);
    stm__buf_free(&lab);
    stm__buf_free(&tail);
    return st;
done:
    stm__buf_free(&head);
    stm__buf_free(&lab);
    stm__buf_free(&tail);
    return stm__fail(detail, st, "out of memory writing segment %u", seg->index);
}

stm_status stm__write_segment(stm__sink *sink, const stm__mem *mem, const stm__segment *seg,
                              const double *times, uint32_t num_vertices,
                              const uint32_t *labels, int level, const uint8_t *payload,
                              size_t payload_size, char *detail)
{
    return write_segment_chunk(sink, STM__TAG_SEGM, mem, seg, times, num_vertices, labels,
                               level, payload, payload_size, detail);
}

stm_status stm__write_reference(stm__sink *sink, const stm__mem *mem, const stm__segment *seg,
                                const double *times, uint32_t num_vertices,
                                const uint32_t *labels, int level, const uint8_t *payload,
                                size_t payload_size, char *detail)
{
    return write_segment_chunk(sink, STM__TAG_REFS, mem, seg, times, num_vertices, labels,
                               level, payload, payload_size, detail);
}

stm_status stm__write_index(stm__sink *sink, const stm__mem *mem,
                            const stm__index_entry *entries, uint32_t num_segments,
                            const double *times, uint64_t num_frames, char *detail)
{
    stm__buf b;
    uint32_t s;
    uint64_t offset = sink->written;
    uint8_t trailer[STM__TRAILER_SIZE];
    stm_status st;
    const void *parts[1];
    size_t sizes[1];
    stm__buf_init(&b, mem);
    if (!stm__buf_reserve(&b, 32 + (size_t)STM__INDEX_ENTRY * num_segments +
                                  8 * (size_t)num_frames))
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory writing the index");
    stm__buf_put_u32(&b, num_segments);
    stm__buf_put_u32(&b, 0);
    stm__buf_put_u64(&b, num_frames);
    for (s = 0; s < num_segments; s++) {
        stm__buf_put_u64(&b, entries[s].offset);
        stm__buf_put_u64(&b, entries[s].size);
        stm__buf_put_u64(&b, entries[s].first_frame);
        stm__buf_put_u32(&b, entries[s].num_frames);
        stm__buf_put_u32(&b, 0);
    }
    /* Format 1.6: the index's times may always be a progression (a reader bounds the
     * frames by each entry's chunk size instead, docs/format.md). */
    put_times(&b, times, num_frames, 1);
    parts[0] = b.data;
    sizes[0] = b.size;
    st = stm__write_chunk(sink, STM__TAG_INDX, parts, sizes, 1, detail);
    stm__buf_free(&b);
    if (st != STM_OK)
        return st;
    stm__put_u64(trailer, offset);
    stm__put_u32(trailer + 8, stm__crc32(0, trailer, 8));
    memcpy(trailer + 12, STM__TRAILER_MAGIC, 4);
    return stm__sink_write(sink, trailer, sizeof(trailer), detail);
}

int stm__times_progression(const double *t, uint64_t n, double *first, double *step)
{
    /* Two candidate steps: the first difference and the mean one; the first that gives
     * every time exactly. */
    double cand[2];
    int c;
    uint64_t i;
    *first = n ? t[0] : 0;
    *step = 0;
    if (n == 0 || !isfinite(t[0]))
        return 0;
    if (n == 1)
        return 1;
    cand[0] = t[1] - t[0];
    cand[1] = (t[n - 1] - t[0]) / (double)(n - 1);
    for (c = 0; c < 2; c++) {
        double d = cand[c];
        if (!(d > 0) || !isfinite(d))
            continue;
        for (i = 0; i < n; i++)
            if (t[0] + (double)i * d != t[i])
                break;
        if (i == n) {
            *step = d;
            return 1;
        }
    }
    return 0;
}
