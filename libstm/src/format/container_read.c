/*
 * container_read.c - reading the .stm container (docs/format.md).  Every size read
 * from the stream is checked against the bytes present before it is used.
 */
#include "format/container.h"
#include "coding/conn_codec.h"
#include "coding/zlib_codec.h"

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

stm_status stm__read_conn(const stm__source *src, const stm__mem *mem, uint64_t offset,
                          const stm__header *hdr, stm__cells *cells, uint64_t *chunk_end,
                          char *detail)
{
    uint32_t tag, crc;
    uint64_t body_size, raw_size, expect;
    stm__buf body;
    uint8_t *raw = NULL;
    stm_status st;
    size_t n = (size_t)hdr->num_cells, total = (size_t)hdr->connectivity_size, c;
    memset(cells, 0, sizeof(*cells));
    st = stm__read_chunk_header(src, offset, &tag, &body_size, &crc, detail);
    if (st != STM_OK)
        return st;
    if (tag != STM__TAG_CONN)
        return stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity chunk is missing");
    stm__buf_init(&body, mem);
    st = stm__read_chunk_body(src, offset, body_size, crc, &body, detail);
    if (st != STM_OK)
        goto done;
    expect = 5 * (uint64_t)n + 4 * (uint64_t)total;
    raw_size = body.size >= 16 ? stm__get_u64(body.data + 8) : 0;
    if (body.size >= 16 && stm__get_u32(body.data) == 2) {
        /* Encoding 2 (format 1.1): raw_size is the coded size.  The writer keeps the
         * raw arrays within 1024 bytes per coded byte (else it writes encoding 1;
         * the densest measured mesh is at ~24:1), so larger counts are not believed
         * before allocating, as zlib's 1032:1 for encoding 1. */
        if (hdr->minor < 1 || raw_size != body.size - 16 ||
            expect > 1024 * (uint64_t)(body.size - 16) + 4096) {
            st = stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity chunk is inconsistent");
            goto done;
        }
        st = stm__conn_decode(mem, body.data + 16, body.size - 16, hdr->num_vertices, n, total,
                              cells, detail);
        if (st == STM_OK) {
            cells->num_vertices = hdr->num_vertices;
            st = stm__cells_validate(hdr->num_vertices, n, cells->types, cells->offsets,
                                     cells->points, detail);
            if (st != STM_OK)
                st = STM_ERROR_CORRUPT;
        }
        if (st == STM_OK)
            *chunk_end = offset + STM__CHUNK_HEADER + body_size;
        goto done;
    }
    if (body.size < 16 || stm__get_u32(body.data) != 1 || raw_size != expect ||
        raw_size > stm__inflate_bound(body.size - 16)) {
        st = stm__fail(detail, STM_ERROR_CORRUPT, "the connectivity chunk is inconsistent");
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
    st = stm__inflate_exact(mem, body.data + 16, body.size - 16, raw, (size_t)raw_size);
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
    *chunk_end = offset + STM__CHUNK_HEADER + body_size;
done:
    stm__free(mem, raw);
    stm__buf_free(&body);
    if (st != STM_OK)
        stm__cells_free(mem, cells);
    return st;
}

stm_status stm__parse_segment(const stm__mem *mem, const uint8_t *body, size_t size,
                              uint32_t num_vertices, stm__segment *seg, char *detail)
{
    stm__cursor c;
    uint32_t g, labels_encoding;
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
    if (c.bad || seg->num_frames == 0 || seg->num_groups == 0 ||
        seg->num_groups > num_vertices || seg->num_groups > 65536 || seg->seg_case > 4 ||
        (uint64_t)seg->num_frames * 8 > c.left)
        return stm__fail(detail, STM_ERROR_CORRUPT, "segment descriptor is inconsistent");
    seg->times = stm__take(&c, (size_t)seg->num_frames * 8);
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
        /* The rank bounds: shape space (codecs 1, 2) k <= min(tau, 3 V_g); trajectory
         * space (codec 3) k <= min(3 tau, V_g). */
        if (seg->groups[g].num_vertices == 0 ||
            (seg->codec == STM__CODEC_TRAJ
                 ? ((uint64_t)seg->groups[g].components > 3 * (uint64_t)seg->num_frames ||
                    seg->groups[g].components > seg->groups[g].num_vertices)
                 : (seg->groups[g].components > seg->num_frames ||
                    (uint64_t)seg->groups[g].components >
                        3 * (uint64_t)seg->groups[g].num_vertices)))
            st = STM_ERROR_CORRUPT;
    }
    labels_encoding = stm__take_u32(&c);
    (void)stm__take_u32(&c);
    labels_size = stm__take_u64(&c);
    if (c.bad || st != STM_OK || vertex_sum != num_vertices || labels_size > c.left ||
        (seg->num_groups == 1) != (labels_encoding == 0) || labels_encoding > 1 ||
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
    seg->payload_raw_size = stm__take_u64(&c);
    seg->payload_size = stm__take_u64(&c);
    if (c.bad || seg->payload_size != c.left ||
        seg->payload_raw_size > stm__inflate_bound(seg->payload_size)) {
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
