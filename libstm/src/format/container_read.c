/*
 * container_read.c - reading the .stm container (docs/format.md).  Every size read
 * from the stream is checked against the bytes present before it is used.
 */
#include "format/container.h"
#include "coding/conn_codec.h"
#include "coding/conn_traversal.h"
#include "coding/conn_order.h"
#include "coding/zlib_codec.h"

#include <float.h>
#include <math.h>

stm_status stm__read_header(const stm__source *src, const stm__mem *mem, stm__header *hdr,
                            char *detail)
{
    uint8_t fixed[STM__HEADER_FIXED];
    uint8_t *all;
    uint32_t num_params, i, flags;
    stm_status st;
    memset(hdr, 0, sizeof(*hdr));
    if (src->size < STM__MAGIC_SIZE)
        return stm__fail(detail, src->size == 0 ? STM_ERROR_TRUNCATED : STM_ERROR_CORRUPT,
                         "the stream is %llu bytes long: not a .stm file",
                         (unsigned long long)src->size);
    st = stm__source_read(src, 0, fixed, STM__MAGIC_SIZE, detail);
    if (st != STM_OK)
        return st;
    if (memcmp(fixed, STM__MAGIC, STM__MAGIC_SIZE) != 0)
        return stm__fail(detail, STM_ERROR_CORRUPT, "bad magic: not a .stm file");
    st = stm__source_read(src, 0, fixed, STM__HEADER_FIXED, detail);
    if (st != STM_OK)
        return stm__fail(detail, STM_ERROR_TRUNCATED, "the header is cut short");
    hdr->major = stm__get_u16(fixed + 8);
    hdr->minor = stm__get_u16(fixed + 10);
    hdr->header_size = stm__get_u32(fixed + 12);
    if (hdr->major != STM_FORMAT_VERSION_MAJOR || hdr->minor > STM_FORMAT_VERSION_MINOR)
        return stm__fail(detail, STM_ERROR_UNSUPPORTED,
                         "format version %u.%u is not supported (this library reads %u.0 to "
                         "%u.%u)",
                         hdr->major, hdr->minor, STM_FORMAT_VERSION_MAJOR,
                         STM_FORMAT_VERSION_MAJOR, STM_FORMAT_VERSION_MINOR);
    num_params = stm__get_u32(fixed + 40);
    if (hdr->header_size < STM__HEADER_FIXED || hdr->header_size > STM__HEADER_MAX ||
        num_params > (STM__HEADER_MAX - STM__HEADER_FIXED) / 16 ||
        hdr->header_size != STM__HEADER_FIXED + 16 * num_params)
        return stm__fail(detail, STM_ERROR_CORRUPT, "inconsistent header size %u",
                         hdr->header_size);
    if (hdr->header_size > src->size)
        return stm__fail(detail, STM_ERROR_TRUNCATED, "the header is cut short");
    all = (uint8_t *)stm__alloc(mem, hdr->header_size);
    if (!all)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
    st = stm__source_read(src, 0, all, hdr->header_size, detail);
    if (st == STM_OK &&
        stm__get_u32(all + hdr->header_size - 4) != stm__crc32(0, all, hdr->header_size - 4))
        st = stm__fail(detail, STM_ERROR_CORRUPT, "the header fails its CRC");
    if (st == STM_OK) {
        flags = stm__get_u32(all + 16);
        hdr->num_vertices = stm__get_u32(all + 20);
        hdr->num_cells = stm__get_u64(all + 24);
        hdr->connectivity_size = stm__get_u64(all + 32);
        /* docs/format.md: flags other than 0 are corrupt in a 1.x file (a new flag
         * would come with a newer minor version, refused above as unsupported). */
        if (flags != 0)
            st = stm__fail(detail, STM_ERROR_CORRUPT, "unknown header flags 0x%x", flags);
        else if (hdr->num_vertices == 0)
            st = stm__fail(detail, STM_ERROR_CORRUPT, "the header has 0 vertices");
        else if (hdr->num_vertices > STM__MAX_VERTICES)
            /* More than any encoder writes; 3 V must also fit the u32 row counts. */
            st = stm__fail(detail, STM_ERROR_CORRUPT,
                           "absurd vertex count %u in the header (at most 2^30)",
                           (unsigned)hdr->num_vertices);
        else if (hdr->num_cells >= UINT32_MAX || hdr->connectivity_size >= UINT32_MAX ||
                 (hdr->num_cells == 0) != (hdr->connectivity_size == 0))
            st = stm__fail(detail, STM_ERROR_CORRUPT, "absurd cell counts in the header");
    }
    if (st == STM_OK) {
        stm__params_defaults(&hdr->params);
        for (i = 0; i < num_params; i++) {
            const uint8_t *p = all + 44 + 16 * i;
            int k = stm__param_index((stm_param)stm__get_u32(p));
            if (k >= 0) {
                hdr->params.value[k] = stm__get_f64(p + 8);
                hdr->has_param[k] = 1;
            }
        }
    }
    stm__free(mem, all);
    return st;
}

stm_status stm__read_chunk_header(const stm__source *src, uint64_t offset, uint32_t *tag,
                                  uint64_t *body_size, uint32_t *body_crc, char *detail)
{
    uint8_t h[STM__CHUNK_HEADER];
    stm_status st = stm__source_read(src, offset, h, sizeof(h), detail);
    if (st != STM_OK)
        return st;
    if (stm__get_u32(h + 20) != stm__crc32(0, h, 20))
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "the chunk header at offset %llu fails its CRC",
                         (unsigned long long)offset);
    *tag = stm__get_u32(h);
    *body_size = stm__get_u64(h + 8);
    *body_crc = stm__get_u32(h + 16);
    if (offset + STM__CHUNK_HEADER > src->size ||
        *body_size > src->size - offset - STM__CHUNK_HEADER)
        return stm__fail(detail, STM_ERROR_TRUNCATED,
                         "the chunk at offset %llu (%llu bytes) runs past the end of the "
                         "stream",
                         (unsigned long long)offset, (unsigned long long)*body_size);
    return STM_OK;
}

stm_status stm__read_chunk_body(const stm__source *src, uint64_t offset,
                                uint64_t body_size, uint32_t body_crc, stm__buf *body,
                                char *detail)
{
    stm_status st;
    body->size = 0;
    if (body_size > SIZE_MAX || !stm__buf_reserve(body, (size_t)body_size))
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory reading %llu bytes",
                         (unsigned long long)body_size);
    st = stm__source_read(src, offset + STM__CHUNK_HEADER, body->data, (size_t)body_size,
                          detail);
    if (st != STM_OK)
        return st;
    body->size = (size_t)body_size;
    if (stm__crc32(0, body->data, body->size) != body_crc)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "the chunk at offset %llu fails its CRC", (unsigned long long)offset);
    return STM_OK;
}

stm_status stm__read_conn_chunk(const stm__source *src, uint64_t offset,
                                const stm__header *hdr, stm__buf *body, uint64_t *chunk_end,
                                char *detail)
{
    uint32_t tag = 0, crc = 0, encoding;
    uint64_t body_size = 0, raw_size, expect;
    stm_status st;
    body->size = 0;
    st = stm__read_chunk_header(src, offset, &tag, &body_size, &crc, detail);
    if (st != STM_OK)
        return st;
    if (tag != STM__TAG_CONN)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity chunk is missing");
    st = stm__read_chunk_body(src, offset, body_size, crc, body, detail);
    if (st != STM_OK)
        return st;
    expect = 5 * hdr->num_cells + 4 * hdr->connectivity_size;
    encoding = body->size >= 16 ? stm__get_u32(body->data) : 0;
    raw_size = body->size >= 16 ? stm__get_u64(body->data + 8) : 0;
    if (encoding >= 2 && encoding <= 4) {
        /* Encoding 2 (format 1.1): raw_size is the coded size.  The writer keeps the
         * raw arrays within 1024 bytes per coded byte (else it writes encoding 1;
         * the densest measured mesh is at ~24:1), so larger counts are not believed
         * before allocating, as zlib's 1032:1 for encoding 1.
         * Encodings 3 (format 1.4, the traversal coder) and 4 (format 1.7, the
         * order-keeping traversal) follow the same rules. */
        unsigned since = encoding == 2 ? 1 : encoding == 3 ? 4 : 7;
        if (hdr->minor < since || raw_size != body->size - 16 ||
            expect > 1024 * (uint64_t)(body->size - 16) + 4096)
            return stm__fail(detail, STM_ERROR_CORRUPT,
                             "the connectivity chunk is inconsistent");
    } else if (encoding != 1 || raw_size != expect ||
               raw_size > stm__inflate_bound(body->size - 16)) {
        return stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity chunk is inconsistent");
    }
    *chunk_end = offset + STM__CHUNK_HEADER + body_size;
    return STM_OK;
}

/* A cell type newer than the file (a quadratic cell, format 1.5, in an older file) is
 * corrupt: no writer of that version could have written it. */
static stm_status check_cell_versions(const stm__header *hdr, const stm__cells *cells,
                                      char *detail)
{
    size_t c;
    for (c = 0; c < cells->num_cells; c++)
        if (stm__cell_format_minor(cells->types[c]) > (int)hdr->minor)
            return stm__fail(detail, STM_ERROR_CORRUPT,
                             "cell %zu has VTK cell type %u, of format 1.%d, in a file of "
                             "format 1.%u",
                             c, (unsigned)cells->types[c],
                             stm__cell_format_minor(cells->types[c]), (unsigned)hdr->minor);
    return STM_OK;
}

stm_status stm__decode_conn(const stm__mem *mem, const stm__header *hdr, const stm__buf *body,
                            stm__cells *cells, char *detail)
{
    uint8_t *raw = NULL;
    stm_status st;
    size_t n = (size_t)hdr->num_cells, total = (size_t)hdr->connectivity_size, c;
    uint64_t raw_size = stm__get_u64(body->data + 8);
    uint32_t encoding;
    memset(cells, 0, sizeof(*cells));
    encoding = stm__get_u32(body->data);
    if (encoding >= 2 && encoding <= 4) {
        const uint8_t *data = body->data + 16;
        size_t size = body->size - 16;
        if (encoding == 2)
            st = stm__conn_decode(mem, data, size, hdr->num_vertices, n, total, cells, detail);
        else if (encoding == 3)
            st = stm__conn_trav_decode(mem, data, size, hdr->num_vertices, n, total, cells,
                                       detail);
        else
            st = stm__conn_order_decode(mem, data, size, hdr->num_vertices, n, total, cells,
                                        detail);
        if (st == STM_OK) {
            cells->num_vertices = hdr->num_vertices;
            st = stm__cells_validate(hdr->num_vertices, n, cells->types, cells->offsets,
                                     cells->points, detail);
            if (st != STM_OK)
                st = STM_ERROR_CORRUPT;
            else
                st = check_cell_versions(hdr, cells, detail);
        }
        goto done;
    }
    raw = (uint8_t *)stm__alloc(mem, (size_t)raw_size);
    cells->types = (uint8_t *)stm__alloc(mem, n + 1);
    cells->offsets = (uint32_t *)stm__alloc_array(mem, n + 1, sizeof(uint32_t));
    cells->points = (uint32_t *)stm__alloc_array(mem, total + 1, sizeof(uint32_t));
    if (!raw || !cells->types || !cells->offsets || !cells->points) {
        st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (connectivity)");
        goto done;
    }
    st = stm__inflate_exact(mem, body->data + 16, body->size - 16, raw, (size_t)raw_size);
    if (st != STM_OK) {
        st = stm__fail(detail, st, "the connectivity does not inflate");
        goto done;
    }
    memcpy(cells->types, raw, n);
    cells->offsets[0] = 0;
    for (c = 0; c < n; c++) {
        uint64_t next = (uint64_t)cells->offsets[c] + stm__get_u32(raw + n + 4 * c);
        if (next > total) {
            st = stm__fail(detail, STM_ERROR_CORRUPT, "cell sizes exceed the connectivity");
            goto done;
        }
        cells->offsets[c + 1] = (uint32_t)next;
    }
    if (n && cells->offsets[n] != total) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "cell sizes disagree with the header");
        goto done;
    }
    for (c = 0; c < total; c++)
        cells->points[c] = stm__get_u32(raw + 5 * n + 4 * c);
    cells->num_cells = n;
    cells->num_vertices = hdr->num_vertices;
    st = stm__cells_validate(hdr->num_vertices, n, cells->types, cells->offsets, cells->points,
                             detail);
    if (st != STM_OK)
        st = STM_ERROR_CORRUPT;
    else
        st = check_cell_versions(hdr, cells, detail);
done:
    stm__free(mem, raw);
    if (st != STM_OK)
        stm__cells_free(mem, cells);
    return st;
}

/* A figure of the record: NaN (not measured) or finite and >= 0. */
static int valid_figure(double x)
{
    return x != x || (x >= 0 && x <= DBL_MAX);
}

/* The segment record of format 1.2 (docs/format.md); the cursor ends after it. */
static stm_status parse_record(stm__cursor *c, stm__segment_record *r, char *detail)
{
    uint32_t size = stm__take_u32(c), i;
    const uint8_t *start;
    stm__cursor rc;
    if (c->bad || size < STM__SEGM_RECORD_SIZE || size > c->left)
        return stm__fail(detail, STM_ERROR_CORRUPT, "segment record is cut short");
    start = stm__take(c, size); /* later minor versions may append fields */
    rc.p = start;
    rc.left = size;
    rc.bad = 0;
    r->present = 1;
    r->placement = stm__take_u32(&rc);
    for (i = 0; i < 3; i++)
        r->origin[i] = stm__take_f64(&rc);
    r->missed = stm__take_u32(&rc);
    (void)stm__take_u32(&rc);
    r->kg_num = stm__take_f64(&rc);
    r->kg_den = stm__take_f64(&rc);
    r->max_error = stm__take_f64(&rc);
    r->motion_num = stm__take_f64(&rc);
    r->motion_den = stm__take_f64(&rc);
    r->sted = stm__take_f64(&rc);
    if (rc.bad || r->placement > (STM__PLACE_FLOAT64 | STM__PLACE_DISPLACEMENT) ||
        r->missed > 15)
        return stm__fail(detail, STM_ERROR_CORRUPT, "segment record is invalid");
    for (i = 0; i < 3; i++)
        if (!(fabs(r->origin[i]) <= 1e300))
            return stm__fail(detail, STM_ERROR_CORRUPT, "segment origin is not finite");
    if (!valid_figure(r->kg_num) || !valid_figure(r->kg_den) ||
        !valid_figure(r->max_error) || !valid_figure(r->motion_num) ||
        !valid_figure(r->motion_den) || !valid_figure(r->sted))
        return stm__fail(detail, STM_ERROR_CORRUPT, "segment record is invalid");
    return STM_OK;
}

double stm__segment_time(const stm__segment *seg, uint32_t i)
{
    return seg->times_list ? stm__get_f64(seg->times_list + 8 * (size_t)i)
                           : seg->times_first + (double)i * seg->times_step;
}

stm_status stm__parse_segment(const stm__mem *mem, const uint8_t *body, size_t size,
                              unsigned minor, uint32_t num_vertices, stm__group_rule rule,
                              stm__segment *seg, char *detail)
{
    stm__cursor c;
    uint32_t g, labels_encoding, extension, times_encoding = 0;
    uint64_t labels_size, vertex_sum = 0;
    const uint8_t *labels_z;
    stm_status st = STM_OK;
    memset(seg, 0, sizeof(*seg));
    c.p = body;
    c.left = size;
    c.bad = 0;
    seg->index = stm__take_u32(&c);
    seg->codec = stm__take_u32(&c);
    seg->first_frame = stm__take_u64(&c);
    seg->num_frames = stm__take_u32(&c);
    seg->seg_case = stm__take_u32(&c);
    seg->num_groups = stm__take_u32(&c);
    seg->quant_bits = stm__take_u32(&c);
    if (minor >= 6) {
        /* Format 1.6: u32 times encoding (0 list, 1 progression), u32 0. */
        times_encoding = stm__take_u32(&c);
        if (stm__take_u32(&c) != 0 || times_encoding > 1)
            return stm__fail(detail, STM_ERROR_CORRUPT, "segment times encoding is invalid");
    }
    if (c.bad || seg->num_frames == 0 || seg->num_groups == 0 ||
        seg->num_groups > num_vertices || seg->num_groups > 65536 || seg->seg_case > 4 ||
        (times_encoding == 0 && (uint64_t)seg->num_frames * 8 > c.left))
        return stm__fail(detail, STM_ERROR_CORRUPT, "segment descriptor is inconsistent");
    if (times_encoding == 0) {
        seg->times_list = stm__take(&c, (size_t)seg->num_frames * 8);
    } else {
        seg->times_first = stm__take_f64(&c);
        seg->times_step = stm__take_f64(&c);
        if (c.bad || !isfinite(seg->times_first) || !isfinite(seg->times_step) ||
            (seg->num_frames > 1 ? !(seg->times_step > 0) : seg->times_step != 0))
            return stm__fail(detail, STM_ERROR_CORRUPT, "segment times are invalid");
    }
    if ((uint64_t)seg->num_groups * 8 > c.left)
        return stm__fail(detail, STM_ERROR_CORRUPT, "segment group table is cut short");
    seg->groups = (stm__group_desc *)stm__alloc_array(mem, seg->num_groups,
                                                      sizeof(stm__group_desc));
    if (!seg->groups)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
    for (g = 0; g < seg->num_groups; g++) {
        seg->groups[g].num_vertices = stm__take_u32(&c);
        seg->groups[g].components = stm__take_u32(&c);
        vertex_sum += seg->groups[g].num_vertices;
        /* The rank bound is the codec's (shape space, codecs 1 and 2: k <= min(tau,
         * 3 V_g); trajectory space, codec 3: k <= min(3 tau, V_g)). */
        if (seg->groups[g].num_vertices == 0 ||
            (rule && !rule(seg->codec, seg->groups[g].num_vertices, seg->num_frames,
                           seg->groups[g].components)))
            st = STM_ERROR_CORRUPT;
    }
    labels_encoding = stm__take_u32(&c);
    extension = stm__take_u32(&c); /* reserved (0) before format 1.2 */
    labels_size = stm__take_u64(&c);
    if (c.bad || st != STM_OK || vertex_sum != num_vertices || labels_size > c.left ||
        (seg->num_groups == 1) != (labels_encoding == 0) || labels_encoding > 1 ||
        extension > 1 ||
        (labels_encoding == 0 && labels_size != 0)) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "segment group table is inconsistent");
        goto fail;
    }
    labels_z = stm__take(&c, (size_t)labels_size);
    if (labels_encoding == 1) {
        uint8_t *raw;
        uint64_t *count;
        uint32_t v;
        if (2 * (uint64_t)num_vertices > stm__inflate_bound(labels_size)) {
            st = stm__fail(detail, STM_ERROR_CORRUPT, "segment labels are cut short");
            goto fail;
        }
        raw = (uint8_t *)stm__alloc_array(mem, num_vertices, 2);
        seg->labels = (uint16_t *)stm__alloc_array(mem, num_vertices, sizeof(uint16_t));
        count = (uint64_t *)stm__calloc_array(mem, seg->num_groups, sizeof(uint64_t));
        if (!raw || !seg->labels || !count) {
            stm__free(mem, raw);
            stm__free(mem, count);
            st = stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
            goto fail;
        }
        st = stm__inflate_exact(mem, labels_z, (size_t)labels_size, raw,
                                2 * (size_t)num_vertices);
        for (v = 0; st == STM_OK && v < num_vertices; v++) {
            seg->labels[v] = stm__get_u16(raw + 2 * v);
            if (seg->labels[v] >= seg->num_groups)
                st = STM_ERROR_CORRUPT;
            else
                count[seg->labels[v]]++;
        }
        for (g = 0; st == STM_OK && g < seg->num_groups; g++)
            if (count[g] != seg->groups[g].num_vertices)
                st = STM_ERROR_CORRUPT;
        stm__free(mem, raw);
        stm__free(mem, count);
        if (st != STM_OK) {
            st = stm__fail(detail, st, "segment labels are invalid");
            goto fail;
        }
    }
    if (extension & 1) {
        st = parse_record(&c, &seg->record, detail);
        if (st != STM_OK)
            goto fail;
    }
    seg->payload_raw_size = stm__take_u64(&c);
    seg->payload_size = stm__take_u64(&c);
    if (c.bad || seg->payload_size != c.left ||
        seg->payload_raw_size > stm__inflate_bound(seg->payload_size) ||
        (!seg->times_list && (uint64_t)seg->num_frames >
                                 (uint64_t)STM__TIMES_PER_BYTE * seg->payload_size +
                                     STM__TIMES_SLACK)) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "segment payload sizes are inconsistent");
        goto fail;
    }
    seg->payload = c.p;
    return STM_OK;
fail:
    stm__segment_free(mem, seg);
    return st;
}

void stm__segment_free(const stm__mem *mem, stm__segment *seg)
{
    stm__free(mem, seg->groups);
    stm__free(mem, seg->labels);
    seg->groups = NULL;
    seg->labels = NULL;
}

/* ---- the index, or a scan of a stream cut short ---- */

int stm__has_valid_trailer(const stm__source *src)
{
    uint8_t trailer[STM__TRAILER_SIZE];
    char ignored[STM__DETAIL_SIZE];
    if (src->size < STM__TRAILER_SIZE ||
        stm__source_read(src, src->size - STM__TRAILER_SIZE, trailer, sizeof(trailer),
                         ignored) != STM_OK)
        return 0;
    return memcmp(trailer + 12, STM__TRAILER_MAGIC, 4) == 0 &&
           stm__get_u32(trailer + 8) == stm__crc32(0, trailer, 8);
}

void stm__stream_index_free(const stm__mem *mem, stm__stream_index *idx)
{
    stm__free(mem, idx->segments);
    stm__free(mem, idx->times);
    memset(idx, 0, sizeof(*idx));
}

/* Reads the index through the trailer.  STM_ERROR_TRUNCATED means "no trailer". */
static stm_status read_index(const stm__source *src, const stm__mem *mem, unsigned minor,
                             uint64_t data_start, stm__buf *body, stm__stream_index *idx,
                             char *detail)
{
    uint32_t times_encoding = 0;
    double first = 0, step = 0;
    uint64_t list;
    uint8_t trailer[STM__TRAILER_SIZE];
    uint64_t index_offset, body_size = 0, s, f, expect_first = 0;
    uint32_t tag = 0, crc = 0;
    stm__cursor c;
    stm_status st;
    if (src->size < data_start + STM__TRAILER_SIZE)
        return STM_ERROR_TRUNCATED;
    st = stm__source_read(src, src->size - STM__TRAILER_SIZE, trailer, sizeof(trailer),
                          detail);
    if (st != STM_OK)
        return st;
    if (memcmp(trailer + 12, STM__TRAILER_MAGIC, 4) != 0)
        return STM_ERROR_TRUNCATED;
    if (stm__get_u32(trailer + 8) != stm__crc32(0, trailer, 8))
        return stm__fail(detail, STM_ERROR_CORRUPT, "the trailer fails its CRC");
    index_offset = stm__get_u64(trailer);
    if (index_offset < data_start ||
        index_offset > src->size - STM__TRAILER_SIZE - STM__CHUNK_HEADER)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the trailer points outside the file");
    st = stm__read_chunk_header(src, index_offset, &tag, &body_size, &crc, detail);
    if (st != STM_OK)
        return STM_ERROR_CORRUPT;
    if (tag != STM__TAG_INDX ||
        index_offset + STM__CHUNK_HEADER + body_size != src->size - STM__TRAILER_SIZE)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the index chunk is misplaced");
    st = stm__read_chunk_body(src, index_offset, body_size, crc, body, detail);
    if (st != STM_OK)
        return st == STM_ERROR_OUT_OF_MEMORY ? st : STM_ERROR_CORRUPT;
    c.p = body->data;
    c.left = body->size;
    c.bad = 0;
    idx->num_segments = stm__take_u32(&c);
    (void)stm__take_u32(&c);
    idx->num_frames = stm__take_u64(&c);
    /* Format 1.6: after the entries, u32 times encoding (0 list, 1 progression), u32 0,
     * then the list or f64 first, f64 step. */
    if (minor >= 6 && !c.bad && (uint64_t)idx->num_segments * STM__INDEX_ENTRY + 8 <= c.left) {
        const uint8_t *tail = c.p + (size_t)idx->num_segments * STM__INDEX_ENTRY;
        times_encoding = stm__get_u32(tail);
        if (times_encoding > 1 || stm__get_u32(tail + 4) != 0)
            return stm__fail(detail, STM_ERROR_CORRUPT, "the index times encoding is invalid");
    } else if (minor >= 6) {
        return stm__fail(detail, STM_ERROR_CORRUPT, "the index sizes are inconsistent");
    }
    /* The counts must account for the body exactly: nothing is allocated beyond
     * what the file holds (a progression: at most STM__TIMES_PER_BYTE frames per byte
     * of each segment's chunk, checked with the entries before the times are made). */
    list = times_encoding ? 16 : 8 * idx->num_frames;
    if (c.bad || (times_encoding == 0 && idx->num_frames > c.left / 8) ||
        (uint64_t)idx->num_segments * STM__INDEX_ENTRY + (minor >= 6 ? 8 : 0) + list != c.left ||
        idx->num_segments == 0 || idx->num_frames == 0)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the index sizes are inconsistent");
    idx->segments = (stm__index_entry *)stm__alloc_array(mem, idx->num_segments,
                                                         sizeof(stm__index_entry));
    if (!idx->segments)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (index)");
    for (s = 0; s < idx->num_segments; s++) {
        stm__index_entry *e = &idx->segments[s];
        e->offset = stm__take_u64(&c);
        e->size = stm__take_u64(&c);
        e->first_frame = stm__take_u64(&c);
        e->num_frames = stm__take_u32(&c);
        (void)stm__take_u32(&c);
        if (e->offset < data_start || e->size < STM__CHUNK_HEADER ||
            e->size > index_offset - e->offset || e->first_frame != expect_first ||
            e->num_frames == 0 || e->num_frames > idx->num_frames - expect_first ||
            (uint64_t)e->num_frames > (uint64_t)STM__TIMES_PER_BYTE * e->size + STM__TIMES_SLACK ||
            (s > 0 && e->offset < idx->segments[s - 1].offset + idx->segments[s - 1].size))
            return stm__fail(detail, STM_ERROR_CORRUPT, "index entry %llu is invalid",
                             (unsigned long long)s);
        expect_first += e->num_frames;
    }
    if (expect_first != idx->num_frames)
        return stm__fail(detail, STM_ERROR_CORRUPT,
                         "the index segments do not cover its frames");
    if (minor >= 6) {
        (void)stm__take_u32(&c);
        (void)stm__take_u32(&c);
    }
    if (times_encoding) {
        first = stm__take_f64(&c);
        step = stm__take_f64(&c);
    }
    idx->times = (double *)stm__alloc_array(mem, (size_t)idx->num_frames, sizeof(double));
    if (!idx->times)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (index)");
    for (f = 0; f < idx->num_frames; f++) {
        idx->times[f] = times_encoding ? first + (double)f * step : stm__take_f64(&c);
        if (!isfinite(idx->times[f]) || (f > 0 && !(idx->times[f] > idx->times[f - 1])))
            return stm__fail(detail, STM_ERROR_CORRUPT, "the frame times are invalid");
    }
    if (times_encoding && (idx->num_frames > 1 ? !(step > 0) : step != 0))
        return stm__fail(detail, STM_ERROR_CORRUPT, "the frame times are invalid");
    return STM_OK;
}

/* Appends one segment found by scanning; 0 on allocation failure. */
static int scan_append(const stm__mem *mem, stm__stream_index *idx, uint32_t *cap_segments,
                       uint64_t *cap_times, const stm__index_entry *e, const stm__segment *seg)
{
    uint32_t i;
    if (idx->num_segments == *cap_segments) {
        uint32_t cap = *cap_segments ? 2 * *cap_segments : 16;
        stm__index_entry *grown =
            (stm__index_entry *)stm__alloc_array(mem, cap, sizeof(*grown));
        if (!grown)
            return 0;
        if (idx->num_segments)
            memcpy(grown, idx->segments, idx->num_segments * sizeof(*grown));
        stm__free(mem, idx->segments);
        idx->segments = grown;
        *cap_segments = cap;
    }
    if (idx->num_frames + e->num_frames > *cap_times) {
        uint64_t cap = *cap_times ? 2 * *cap_times : 256;
        double *grown;
        while (cap < idx->num_frames + e->num_frames)
            cap *= 2;
        grown = (double *)stm__alloc_array(mem, (size_t)cap, sizeof(double));
        if (!grown)
            return 0;
        if (idx->num_frames)
            memcpy(grown, idx->times, (size_t)idx->num_frames * sizeof(double));
        stm__free(mem, idx->times);
        idx->times = grown;
        *cap_times = cap;
    }
    idx->segments[idx->num_segments++] = *e;
    for (i = 0; i < e->num_frames; i++)
        idx->times[idx->num_frames + i] = stm__segment_time(seg, i);
    idx->num_frames += e->num_frames;
    return 1;
}

/* Recovery for a stream without a valid trailer: keep every complete segment. */
static stm_status scan_segments(const stm__source *src, const stm__mem *mem, unsigned minor,
                                uint64_t offset, uint32_t num_vertices, stm__group_rule rule,
                                stm__buf *body, stm__stream_index *idx, char *detail)
{
    uint32_t cap_segments = 0;
    uint64_t cap_times = 0;
    char ignored[STM__DETAIL_SIZE];
    idx->truncated = 1;
    for (;;) {
        uint32_t tag = 0, crc = 0, i;
        uint64_t body_size = 0;
        stm__segment seg;
        stm__index_entry e;
        stm_status st = stm__read_chunk_header(src, offset, &tag, &body_size, &crc, ignored);
        if (st != STM_OK)
            break;
        if (tag != STM__TAG_SEGM) {
            if (tag == STM__TAG_INDX)
                break;
            offset += STM__CHUNK_HEADER + body_size; /* unknown chunk: skip */
            continue;
        }
        st = stm__read_chunk_body(src, offset, body_size, crc, body, ignored);
        if (st == STM_ERROR_OUT_OF_MEMORY)
            return stm__fail(detail, st, "out of memory scanning segments");
        if (st != STM_OK)
            break;
        st = stm__parse_segment(mem, body->data, body->size, minor, num_vertices, rule, &seg,
                                ignored);
        if (st == STM_ERROR_OUT_OF_MEMORY)
            return stm__fail(detail, st, "out of memory scanning segments");
        if (st != STM_OK)
            break;
        st = STM_OK;
        if (seg.first_frame != idx->num_frames || seg.index != idx->num_segments)
            st = STM_ERROR_CORRUPT;
        for (i = 0; st == STM_OK && i < seg.num_frames; i++) {
            double t = stm__segment_time(&seg, i);
            double prev = i ? stm__segment_time(&seg, i - 1)
                            : idx->num_frames ? idx->times[idx->num_frames - 1] : -HUGE_VAL;
            if (!isfinite(t) || !(t > prev))
                st = STM_ERROR_CORRUPT;
        }
        if (st == STM_OK) {
            e.offset = offset;
            e.size = STM__CHUNK_HEADER + body_size;
            e.first_frame = seg.first_frame;
            e.num_frames = seg.num_frames;
            if (!scan_append(mem, idx, &cap_segments, &cap_times, &e, &seg)) {
                stm__segment_free(mem, &seg);
                return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                                 "out of memory scanning segments");
            }
        }
        stm__segment_free(mem, &seg);
        if (st != STM_OK)
            break;
        offset += STM__CHUNK_HEADER + body_size;
    }
    return STM_OK;
}

stm_status stm__read_stream_index(const stm__source *src, const stm__mem *mem,
                                  unsigned minor, uint64_t data_start, uint32_t num_vertices,
                                  stm__group_rule rule, stm__buf *body,
                                  stm__stream_index *idx, char *detail)
{
    stm_status st;
    memset(idx, 0, sizeof(*idx));
    st = read_index(src, mem, minor, data_start, body, idx, detail);
    if (st == STM_ERROR_TRUNCATED) {
        stm__stream_index_free(mem, idx);
        st = scan_segments(src, mem, minor, data_start, num_vertices, rule, body, idx, detail);
        if (st == STM_OK)
            stm__fail(detail, STM_OK,
                      "the stream has no index (cut short): %u complete segments, "
                      "%llu frames recovered",
                      idx->num_segments, (unsigned long long)idx->num_frames);
    } else if (st == STM_ERROR_CORRUPT && detail[0] == 0) {
        stm__fail(detail, st, "the index is corrupt");
    }
    body->size = 0;
    if (st != STM_OK)
        stm__stream_index_free(mem, idx);
    return st;
}
