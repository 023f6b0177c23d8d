/*
 * decoder.c - the random-access decoder (Section 4.4, "Decoder": Eq. 7, then Eq. 5
 * per group, then the groups put back in vertex order).
 *
 * Opening reads the header, the connectivity and the index (or, in a file cut short,
 * scans the segments).  One segment at a time is kept decoded: stepping through the
 * frames of a segment costs 3 |V| k multiply-adds per frame, without inflating again.
 */
#include "format/container.h"
#include "paper/payload_pca.h"
#include "traj/traj.h"
#include "coding/zlib_codec.h"

#include <math.h>

typedef struct segment_entry {
    uint64_t offset, size, first_frame;
    uint32_t num_frames;
} segment_entry;

struct stm_decoder {
    stm__mem mem;
    char detail[STM__DETAIL_SIZE];
    int is_open;
    stm__source source;
    stm__header header;
    stm__cells cells;
    uint64_t data_start;             /* end of the CONN chunk */
    int truncated;

    segment_entry *segments;
    uint32_t num_segments;
    double *times;
    uint64_t num_frames;

    /* The decoded segment kept between calls. */
    int64_t cached;                  /* segment index, -1 if none */
    stm__segment seg;
    stm__buf body;
    stm__buf scratch;
    stm__pca_group *groups;
    uint32_t **group_vertices;       /* per group, when num_groups > 1 */
    float *row;                      /* one group's rows of one frame */

    /* Codec 3 (traj.h): the decoded groups, the correction block and its decoded
     * chunk, and the mesh structures of the prediction (built on first use; the
     * one-group traversal is kept across segments). */
    stm__traj_group *traj;
    stm__traj_corr_index corr;
    stm__buf corr_bytes;             /* the correction block, owned */
    stm__traj_corr_chunk corr_chunk; /* the decoded chunk's nonzero corrections */
    int64_t corr_cached;             /* chunk in corr_chunk, -1 if none */
    float *traj_scratch;             /* 3 STM__TRAJ_CHUNK */
    int mesh_ready;
    stm__graph graph;
    stm__tri_mesh tri;
    stm__traversal trav_all;         /* every vertex, for one-group segments */
    int trav_all_ready;
};

stm_status stm_decoder_create(stm_decoder **out, const stm_allocator *allocator)
{
    stm__mem mem;
    stm_decoder *dec;
    if (!out)
        return STM_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    stm__mem_init(&mem, allocator);
    dec = (stm_decoder *)stm__alloc(&mem, sizeof(*dec));
    if (!dec)
        return STM_ERROR_OUT_OF_MEMORY;
    memset(dec, 0, sizeof(*dec));
    dec->mem = mem;
    dec->cached = -1;
    stm__buf_init(&dec->body, &dec->mem);
    stm__buf_init(&dec->scratch, &dec->mem);
    stm__buf_init(&dec->corr_bytes, &dec->mem);
    dec->corr_cached = -1;
    *out = dec;
    return STM_OK;
}

static void drop_cache(stm_decoder *dec)
{
    uint32_t g;
    if (dec->groups) {
        for (g = 0; g < dec->seg.num_groups; g++)
            stm__pca_group_free(&dec->mem, &dec->groups[g]);
        stm__free(&dec->mem, dec->groups);
    }
    if (dec->group_vertices) {
        for (g = 0; g < dec->seg.num_groups; g++)
            stm__free(&dec->mem, dec->group_vertices[g]);
        stm__free(&dec->mem, dec->group_vertices);
    }
    stm__free(&dec->mem, dec->row);
    if (dec->traj) {
        for (g = 0; g < dec->seg.num_groups; g++)
            stm__traj_group_free(&dec->mem, &dec->traj[g]);
        stm__free(&dec->mem, dec->traj);
        dec->traj = NULL;
    }
    stm__traj_corr_index_free(&dec->mem, &dec->corr);
    dec->corr_cached = -1;
    stm__segment_free(&dec->mem, &dec->seg);
    memset(&dec->seg, 0, sizeof(dec->seg));
    dec->groups = NULL;
    dec->group_vertices = NULL;
    dec->row = NULL;
    dec->cached = -1;
}

static void close_stream(stm_decoder *dec)
{
    drop_cache(dec);
    if (dec->mesh_ready) {
        stm__graph_free(&dec->mem, &dec->graph);
        stm__tri_mesh_free(&dec->mem, &dec->tri);
        dec->mesh_ready = 0;
    }
    if (dec->trav_all_ready) {
        stm__traversal_free(&dec->mem, &dec->trav_all);
        dec->trav_all_ready = 0;
    }
    stm__source_close(&dec->source);
    stm__cells_free(&dec->mem, &dec->cells);
    stm__free(&dec->mem, dec->segments);
    stm__free(&dec->mem, dec->times);
    dec->segments = NULL;
    dec->times = NULL;
    dec->num_segments = 0;
    dec->num_frames = 0;
    dec->truncated = 0;
    dec->data_start = 0;
    dec->is_open = 0;
    memset(&dec->header, 0, sizeof(dec->header));
}

void stm_decoder_free(stm_decoder *dec)
{
    stm__mem mem;
    if (!dec)
        return;
    mem = dec->mem;
    close_stream(dec);
    stm__buf_free(&dec->body);
    stm__buf_free(&dec->scratch);
    stm__buf_free(&dec->corr_bytes);
    stm__traj_corr_chunk_free(&mem, &dec->corr_chunk);
    stm__free(&mem, dec->traj_scratch);
    stm__free(&mem, dec);
}

const char *stm_decoder_error_detail(const stm_decoder *dec)
{
    return dec ? dec->detail : "";
}

/* Reads the index through the trailer.  STM_ERROR_TRUNCATED means "no trailer". */
static stm_status read_index(stm_decoder *dec, uint64_t data_start)
{
    const stm__source *src = &dec->source;
    uint8_t trailer[STM__TRAILER_SIZE];
    uint64_t index_offset, body_size, s, f, expect_first = 0;
    uint32_t tag, crc;
    stm__cursor c;
    stm_status st;
    if (src->size < data_start + STM__TRAILER_SIZE)
        return STM_ERROR_TRUNCATED;
    st = stm__source_read(src, src->size - STM__TRAILER_SIZE, trailer, sizeof(trailer),
                          dec->detail);
    if (st != STM_OK)
        return st;
    if (memcmp(trailer + 12, STM__TRAILER_MAGIC, 4) != 0)
        return STM_ERROR_TRUNCATED;
    if (stm__get_u32(trailer + 8) != stm__crc32(0, trailer, 8))
        return stm__fail(dec->detail, STM_ERROR_CORRUPT, "the trailer fails its CRC");
    index_offset = stm__get_u64(trailer);
    if (index_offset < data_start ||
        index_offset > src->size - STM__TRAILER_SIZE - STM__CHUNK_HEADER)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT, "the trailer points outside the file");
    st = stm__read_chunk_header(src, index_offset, &tag, &body_size, &crc, dec->detail);
    if (st != STM_OK)
        return STM_ERROR_CORRUPT;
    if (tag != STM__TAG_INDX ||
        index_offset + STM__CHUNK_HEADER + body_size != src->size - STM__TRAILER_SIZE)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT, "the index chunk is misplaced");
    st = stm__read_chunk_body(src, index_offset, body_size, crc, &dec->body, dec->detail);
    if (st != STM_OK)
        return st == STM_ERROR_OUT_OF_MEMORY ? st : STM_ERROR_CORRUPT;
    c.p = dec->body.data;
    c.left = dec->body.size;
    c.bad = 0;
    dec->num_segments = stm__take_u32(&c);
    (void)stm__take_u32(&c);
    dec->num_frames = stm__take_u64(&c);
    /* The counts must account for the body exactly: nothing is allocated beyond
     * what the file holds. */
    if (c.bad || dec->num_frames > c.left / 8 ||
        (uint64_t)dec->num_segments * STM__INDEX_ENTRY + 8 * dec->num_frames != c.left ||
        dec->num_segments == 0 || dec->num_frames == 0)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT, "the index sizes are inconsistent");
    dec->segments = (segment_entry *)stm__alloc_array(&dec->mem, dec->num_segments,
                                                      sizeof(segment_entry));
    dec->times = (double *)stm__alloc_array(&dec->mem, (size_t)dec->num_frames,
                                            sizeof(double));
    if (!dec->segments || !dec->times)
        return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (index)");
    for (s = 0; s < dec->num_segments; s++) {
        segment_entry *e = &dec->segments[s];
        e->offset = stm__take_u64(&c);
        e->size = stm__take_u64(&c);
        e->first_frame = stm__take_u64(&c);
        e->num_frames = stm__take_u32(&c);
        (void)stm__take_u32(&c);
        if (e->offset < data_start || e->size < STM__CHUNK_HEADER ||
            e->size > index_offset - e->offset || e->first_frame != expect_first ||
            e->num_frames == 0 || e->num_frames > dec->num_frames - expect_first ||
            (s > 0 && e->offset < dec->segments[s - 1].offset + dec->segments[s - 1].size))
            return stm__fail(dec->detail, STM_ERROR_CORRUPT, "index entry %llu is invalid",
                             (unsigned long long)s);
        expect_first += e->num_frames;
    }
    if (expect_first != dec->num_frames)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                         "the index segments do not cover its frames");
    for (f = 0; f < dec->num_frames; f++) {
        dec->times[f] = stm__take_f64(&c);
        if (!isfinite(dec->times[f]) || (f > 0 && !(dec->times[f] > dec->times[f - 1])))
            return stm__fail(dec->detail, STM_ERROR_CORRUPT, "the frame times are invalid");
    }
    return STM_OK;
}

/* Appends one segment found by scanning; 0 on allocation failure. */
static int scan_append(stm_decoder *dec, uint32_t *cap_segments, uint64_t *cap_times,
                       const segment_entry *e, const uint8_t *times)
{
    uint32_t i;
    if (dec->num_segments == *cap_segments) {
        uint32_t cap = *cap_segments ? 2 * *cap_segments : 16;
        segment_entry *grown =
            (segment_entry *)stm__alloc_array(&dec->mem, cap, sizeof(*grown));
        if (!grown)
            return 0;
        if (dec->num_segments)
            memcpy(grown, dec->segments, dec->num_segments * sizeof(*grown));
        stm__free(&dec->mem, dec->segments);
        dec->segments = grown;
        *cap_segments = cap;
    }
    if (dec->num_frames + e->num_frames > *cap_times) {
        uint64_t cap = *cap_times ? 2 * *cap_times : 256;
        double *grown;
        while (cap < dec->num_frames + e->num_frames)
            cap *= 2;
        grown = (double *)stm__alloc_array(&dec->mem, (size_t)cap, sizeof(double));
        if (!grown)
            return 0;
        if (dec->num_frames)
            memcpy(grown, dec->times, (size_t)dec->num_frames * sizeof(double));
        stm__free(&dec->mem, dec->times);
        dec->times = grown;
        *cap_times = cap;
    }
    dec->segments[dec->num_segments++] = *e;
    for (i = 0; i < e->num_frames; i++)
        dec->times[dec->num_frames + i] = stm__get_f64(times + 8 * (size_t)i);
    dec->num_frames += e->num_frames;
    return 1;
}

/* Recovery for a stream without a valid trailer: keep every complete segment. */
static stm_status scan_segments(stm_decoder *dec, uint64_t offset)
{
    uint32_t cap_segments = 0;
    uint64_t cap_times = 0;
    char ignored[STM__DETAIL_SIZE];
    dec->truncated = 1;
    for (;;) {
        uint32_t tag, crc, i;
        uint64_t body_size;
        stm__segment seg;
        segment_entry e;
        stm_status st = stm__read_chunk_header(&dec->source, offset, &tag, &body_size, &crc,
                                               ignored);
        if (st != STM_OK)
            break;
        if (tag != STM__TAG_SEGM) {
            if (tag == STM__TAG_INDX)
                break;
            offset += STM__CHUNK_HEADER + body_size; /* unknown chunk: skip */
            continue;
        }
        st = stm__read_chunk_body(&dec->source, offset, body_size, crc, &dec->body, ignored);
        if (st == STM_ERROR_OUT_OF_MEMORY)
            return stm__fail(dec->detail, st, "out of memory scanning segments");
        if (st != STM_OK)
            break;
        st = stm__parse_segment(&dec->mem, dec->body.data, dec->body.size,
                                dec->header.num_vertices, &seg, ignored);
        if (st == STM_ERROR_OUT_OF_MEMORY)
            return stm__fail(dec->detail, st, "out of memory scanning segments");
        if (st != STM_OK)
            break;
        st = STM_OK;
        if (seg.first_frame != dec->num_frames || seg.index != dec->num_segments)
            st = STM_ERROR_CORRUPT;
        for (i = 0; st == STM_OK && i < seg.num_frames; i++) {
            double t = stm__get_f64(seg.times + 8 * (size_t)i);
            double prev = i ? stm__get_f64(seg.times + 8 * (size_t)(i - 1))
                            : dec->num_frames ? dec->times[dec->num_frames - 1] : -HUGE_VAL;
            if (!isfinite(t) || !(t > prev))
                st = STM_ERROR_CORRUPT;
        }
        if (st == STM_OK) {
            e.offset = offset;
            e.size = STM__CHUNK_HEADER + body_size;
            e.first_frame = seg.first_frame;
            e.num_frames = seg.num_frames;
            if (!scan_append(dec, &cap_segments, &cap_times, &e, seg.times)) {
                stm__segment_free(&dec->mem, &seg);
                return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY,
                                 "out of memory scanning segments");
            }
        }
        stm__segment_free(&dec->mem, &seg);
        if (st != STM_OK)
            break;
        offset += STM__CHUNK_HEADER + body_size;
    }
    return STM_OK;
}

/* 1 if the stream ends in a trailer whose CRC checks: the file was written to the
 * end, so a chunk running past its end is corrupt, not cut short. */
static int has_valid_trailer(const stm__source *src)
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

static stm_status open_stream(stm_decoder *dec)
{
    stm_status st;
    dec->detail[0] = 0;
    st = stm__read_header(&dec->source, &dec->mem, &dec->header, dec->detail);
    if (st == STM_OK) {
        st = stm__read_conn(&dec->source, &dec->mem, dec->header.header_size, &dec->header,
                            &dec->cells, &dec->data_start, dec->detail);
        if (st == STM_ERROR_TRUNCATED && has_valid_trailer(&dec->source))
            st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                           "the connectivity chunk runs past the end of a complete stream");
    }
    if (st == STM_OK) {
        st = read_index(dec, dec->data_start);
        if (st == STM_ERROR_TRUNCATED) {
            stm__free(&dec->mem, dec->segments);
            stm__free(&dec->mem, dec->times);
            dec->segments = NULL;
            dec->times = NULL;
            dec->num_segments = 0;
            dec->num_frames = 0;
            st = scan_segments(dec, dec->data_start);
            if (st == STM_OK)
                stm__fail(dec->detail, STM_OK,
                          "the stream has no index (cut short): %u complete segments, "
                          "%llu frames recovered",
                          dec->num_segments, (unsigned long long)dec->num_frames);
        } else if (st == STM_ERROR_CORRUPT && dec->detail[0] == 0) {
            stm__fail(dec->detail, st, "the index is corrupt");
        }
    }
    dec->body.size = 0;
    if (st != STM_OK) {
        char keep[STM__DETAIL_SIZE];
        memcpy(keep, dec->detail, sizeof(keep));
        close_stream(dec);
        memcpy(dec->detail, keep, sizeof(keep));
        return st;
    }
    dec->is_open = 1;
    return STM_OK;
}

stm_status stm_decoder_open_file(stm_decoder *dec, const char *path)
{
    stm_status st;
    if (!dec || !path)
        return dec ? stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "path is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    close_stream(dec);
    st = stm__source_open_file(&dec->source, path, dec->detail);
    if (st != STM_OK)
        return st;
    return open_stream(dec);
}

stm_status stm_decoder_open_memory(stm_decoder *dec, const void *data, size_t size)
{
    if (!dec || (!data && size))
        return dec ? stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "data is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    close_stream(dec);
    stm__source_open_memory(&dec->source, data ? data : "", size);
    return open_stream(dec);
}

int stm_decoder_is_truncated(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->truncated : 0;
}

unsigned stm_decoder_format_version(const stm_decoder *dec)
{
    return dec && dec->is_open ? (unsigned)dec->header.major * 256u + dec->header.minor : 0;
}

uint32_t stm_decoder_num_vertices(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->header.num_vertices : 0;
}

uint64_t stm_decoder_num_frames(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->num_frames : 0;
}

size_t stm_decoder_num_cells(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->cells.num_cells : 0;
}

size_t stm_decoder_connectivity_size(const stm_decoder *dec)
{
    return dec && dec->is_open && dec->cells.num_cells ? dec->cells.offsets[dec->cells.num_cells]
                                                       : 0;
}

uint64_t stm_decoder_connectivity_bytes(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->data_start - dec->header.header_size : 0;
}

static stm_status check_open(stm_decoder *dec)
{
    if (!dec)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->is_open)
        return stm__fail(dec->detail, STM_ERROR_BAD_STATE, "no stream is open");
    return STM_OK;
}

stm_status stm_decoder_get_cells(const stm_decoder *dec, uint8_t *cell_types,
                                 uint32_t *cell_offsets, uint32_t *connectivity)
{
    size_t n;
    if (!dec || !dec->is_open)
        return dec ? STM_ERROR_BAD_STATE : STM_ERROR_INVALID_ARGUMENT;
    n = dec->cells.num_cells;
    if (cell_types && n)
        memcpy(cell_types, dec->cells.types, n);
    if (cell_offsets)
        memcpy(cell_offsets, dec->cells.offsets, (n + 1) * sizeof(uint32_t));
    if (connectivity && n)
        memcpy(connectivity, dec->cells.points, dec->cells.offsets[n] * sizeof(uint32_t));
    return STM_OK;
}

stm_status stm_decoder_get_times(const stm_decoder *dec, double *times)
{
    if (!dec || !times)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->is_open)
        return STM_ERROR_BAD_STATE;
    if (dec->num_frames)
        memcpy(times, dec->times, (size_t)dec->num_frames * sizeof(double));
    return STM_OK;
}

stm_status stm_decoder_get_param(const stm_decoder *dec, stm_param param, double *value)
{
    int i;
    if (!dec || !value)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->is_open)
        return STM_ERROR_BAD_STATE;
    i = stm__param_index(param);
    if (i < 0 || !dec->header.has_param[i])
        return STM_ERROR_INVALID_ARGUMENT;
    *value = dec->header.params.value[i];
    return STM_OK;
}

uint32_t stm_decoder_num_segments(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->num_segments : 0;
}

/* Reads, checks and parses segment s into dec->seg (payload not inflated). */
static stm_status load_segment(stm_decoder *dec, uint32_t s)
{
    const segment_entry *e = &dec->segments[s];
    uint32_t tag, crc;
    uint64_t body_size;
    stm_status st;
    drop_cache(dec);
    st = stm__read_chunk_header(&dec->source, e->offset, &tag, &body_size, &crc, dec->detail);
    if (st == STM_OK && (tag != STM__TAG_SEGM || STM__CHUNK_HEADER + body_size != e->size))
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT, "segment %u: the chunk is not where "
                       "the index says", s);
    if (st == STM_OK)
        st = stm__read_chunk_body(&dec->source, e->offset, body_size, crc, &dec->body,
                                  dec->detail);
    if (st == STM_OK)
        st = stm__parse_segment(&dec->mem, dec->body.data, dec->body.size,
                                dec->header.num_vertices, &dec->seg, dec->detail);
    if (st == STM_OK && (dec->seg.first_frame != e->first_frame ||
                         dec->seg.num_frames != e->num_frames || dec->seg.index != s)) {
        stm__segment_free(&dec->mem, &dec->seg);
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                       "segment %u disagrees with the index", s);
    }
    if (st == STM_ERROR_TRUNCATED)
        st = STM_ERROR_CORRUPT; /* the index promised these bytes */
    if (st != STM_OK)
        memset(&dec->seg, 0, sizeof(dec->seg));
    return st;
}

/* Codec 3: the traversal of group g (cached for one-group segments), building the
 * mesh structures on first use. */
static stm_status traj_traversal(stm_decoder *dec, const uint32_t *verts, uint32_t n,
                                 stm__traversal *own, const stm__traversal **out)
{
    stm_status st;
    if (!dec->mesh_ready) {
        st = stm__graph_build(&dec->mem, &dec->graph, dec->header.num_vertices,
                              dec->cells.num_cells, dec->cells.types, dec->cells.offsets,
                              dec->cells.points);
        if (st != STM_OK)
            return st;
        st = stm__tri_mesh_build(&dec->mem, &dec->cells, dec->header.num_vertices, &dec->tri);
        if (st != STM_OK) {
            stm__graph_free(&dec->mem, &dec->graph);
            return st;
        }
        dec->mesh_ready = 1;
    }
    if (!verts) {
        if (!dec->trav_all_ready) {
            uint32_t *all = (uint32_t *)stm__alloc_array(&dec->mem, (size_t)n + 1,
                                                         sizeof(uint32_t));
            uint32_t v;
            if (!all)
                return STM_ERROR_OUT_OF_MEMORY;
            for (v = 0; v < n; v++)
                all[v] = v;
            st = stm__traversal_build(&dec->mem, &dec->graph, &dec->tri, all, n,
                                      &dec->trav_all);
            stm__free(&dec->mem, all);
            if (st != STM_OK)
                return st;
            dec->trav_all_ready = 1;
        }
        *out = &dec->trav_all;
        return STM_OK;
    }
    st = stm__traversal_build(&dec->mem, &dec->graph, &dec->tri, verts, n, own);
    *out = own;
    return st;
}

/* Codec 3 (traj.h, docs/format.md): parses and dequantizes every group of dec->seg
 * into dec->traj, and indexes its correction block. */
static stm_status decode_traj(stm_decoder *dec)
{
    const stm__segment *seg = &dec->seg;
    uint32_t G = seg->num_groups, g, v, flags, tau = seg->num_frames;
    uint32_t *verts = NULL, *fill = NULL;
    stm__cursor c;
    stm_status st = STM_OK;
    if (seg->quant_bits != 0 || seg->payload_raw_size != seg->payload_size)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                         "segment %u: codec 3 payloads are stored, not deflated", seg->index);
    for (g = 0; g < G; g++) {
        uint32_t nv = seg->groups[g].num_vertices, k = seg->groups[g].components;
        if (k > nv || k > 3 * tau)
            return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                             "segment %u: group %u has %u components for %u vertices and %u "
                             "frames", seg->index, g, k, nv, tau);
    }
    /* The writer pads the payload so that its vertices are at most
     * STM__TRAJ_INTS_PER_BYTE per byte: more are not believed before the per-vertex
     * arrays are allocated. */
    if ((uint64_t)dec->header.num_vertices >
        STM__TRAJ_INTS_PER_BYTE * (uint64_t)seg->payload_size + 4096)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                         "segment %u: the payload is too short for %u vertices", seg->index,
                         dec->header.num_vertices);
    dec->traj = (stm__traj_group *)stm__calloc_array(&dec->mem, G, sizeof(stm__traj_group));
    if (!dec->traj_scratch)
        dec->traj_scratch = (float *)stm__alloc_array(&dec->mem, 3 * STM__TRAJ_CHUNK,
                                                      sizeof(float));
    if (G > 1) {
        verts = (uint32_t *)stm__alloc_array(&dec->mem, dec->header.num_vertices,
                                             sizeof(uint32_t));
        fill = (uint32_t *)stm__calloc_array(&dec->mem, G + 1, sizeof(uint32_t));
    }
    if (!dec->traj || !dec->traj_scratch || (G > 1 && (!verts || !fill))) {
        st = stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
        goto done;
    }
    if (G > 1) {
        /* Group vertex lists, back to back, in increasing id order. */
        for (g = 1; g <= G; g++)
            fill[g] = fill[g - 1] + seg->groups[g - 1].num_vertices;
        for (v = 0; v < dec->header.num_vertices; v++)
            verts[fill[seg->labels[v]]++] = v;
        for (g = G; g > 0; g--)
            fill[g] = fill[g - 1];
        fill[0] = 0;
    }
    c.p = seg->payload;
    c.left = (size_t)seg->payload_size;
    c.bad = 0;
    flags = stm__take_u32(&c);
    if (c.bad || flags > 1) {
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT, "segment %u: invalid codec 3 flags",
                       seg->index);
        goto done;
    }
    for (g = 0; g < G && st == STM_OK; g++) {
        uint32_t nv = seg->groups[g].num_vertices;
        stm__traversal own;
        const stm__traversal *trav;
        stm__traj_codes codes;
        memset(&own, 0, sizeof(own));
        st = traj_traversal(dec, G > 1 ? verts + fill[g] : NULL, nv, &own, &trav);
        if (st != STM_OK) {
            stm__fail(dec->detail, st, "out of memory (traversal)");
            break;
        }
        st = stm__traj_read_group(&dec->mem, &c, nv, tau, seg->groups[g].components, trav,
                                  &codes, dec->detail);
        if (G > 1)
            stm__traversal_free(&dec->mem, &own);
        if (st != STM_OK)
            break;
        st = stm__traj_codes_dequantize(&dec->mem, &codes, &dec->traj[g]);
        stm__traj_codes_free(&dec->mem, &codes);
        if (st != STM_OK)
            stm__fail(dec->detail, st, "out of memory (segment %u)", seg->index);
    }
    if (st == STM_OK && flags & 1) {
        /* Keep the correction bytes: the body buffer is reused by the next segment. */
        dec->corr_bytes.size = 0;
        if (c.left < 12) {
            st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                           "segment %u: the correction block is cut short", seg->index);
            goto done;
        }
        if (!stm__buf_append(&dec->corr_bytes, c.p, c.left)) {
            st = stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
            goto done;
        }
        c.p = dec->corr_bytes.data;
        st = stm__traj_read_corr_index(&dec->mem, &c, tau, &dec->corr, dec->detail);
    }
    if (st == STM_OK && c.left != 0)
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                       "segment %u: %zu bytes after the codec 3 payload", seg->index, c.left);
done:
    stm__free(&dec->mem, verts);
    stm__free(&dec->mem, fill);
    if (st != STM_OK && dec->traj) {
        for (g = 0; g < G; g++)
            stm__traj_group_free(&dec->mem, &dec->traj[g]);
        stm__free(&dec->mem, dec->traj);
        dec->traj = NULL;
        stm__traj_corr_index_free(&dec->mem, &dec->corr);
    }
    return st;
}

/* Makes segment s the decoded, cached one. */
static stm_status ensure_decoded(stm_decoder *dec, uint32_t s)
{
    uint32_t g, v, G;
    size_t largest = 0;
    stm_status st;
    if (dec->cached == (int64_t)s && dec->groups)
        return STM_OK;
    st = load_segment(dec, s);
    if (st != STM_OK)
        return st;
    G = dec->seg.num_groups;
    dec->groups = (stm__pca_group *)stm__calloc_array(&dec->mem, G, sizeof(stm__pca_group));
    if (!dec->groups) {
        drop_cache(dec);
        return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    if (dec->seg.codec == STM__CODEC_TRAJ)
        st = decode_traj(dec);
    else
        st = stm__payload_decode(&dec->mem, &dec->seg, dec->groups, &dec->scratch,
                                 dec->detail);
    if (st != STM_OK) {
        stm__free(&dec->mem, dec->groups);
        dec->groups = NULL;
        drop_cache(dec);
        return st;
    }
    if (G > 1) {
        uint32_t *fill = (uint32_t *)stm__calloc_array(&dec->mem, G, sizeof(uint32_t));
        dec->group_vertices = (uint32_t **)stm__calloc_array(&dec->mem, G, sizeof(uint32_t *));
        if (!fill || !dec->group_vertices) {
            stm__free(&dec->mem, fill);
            drop_cache(dec);
            return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
        }
        for (g = 0; g < G; g++) {
            dec->group_vertices[g] = (uint32_t *)stm__alloc_array(
                &dec->mem, dec->seg.groups[g].num_vertices, sizeof(uint32_t));
            if (!dec->group_vertices[g]) {
                stm__free(&dec->mem, fill);
                drop_cache(dec);
                return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
            }
            if (3 * (size_t)dec->seg.groups[g].num_vertices > largest)
                largest = 3 * (size_t)dec->seg.groups[g].num_vertices;
        }
        for (v = 0; v < dec->header.num_vertices; v++) {
            g = dec->seg.labels[v];
            dec->group_vertices[g][fill[g]++] = v;
        }
        stm__free(&dec->mem, fill);
        dec->row = (float *)stm__alloc_array(&dec->mem, largest, sizeof(float));
        if (!dec->row) {
            drop_cache(dec);
            return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory");
        }
    }
    /* The compressed body is no longer needed; the payload pointers die with it. */
    dec->seg.payload = NULL;
    dec->seg.times = NULL;
    dec->cached = s;
    return STM_OK;
}

static uint32_t find_segment(const stm_decoder *dec, uint64_t t)
{
    uint32_t lo = 0, hi = dec->num_segments - 1;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo + 1) / 2;
        if (dec->segments[mid].first_frame <= t)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

/* Eq. 5 for one frame of one group: rows = centre + sum_j score_j * coeff[t][j].
 * Every frame is computed by this one loop, in the same order, so that a frame read
 * alone is bitwise equal to the same frame read in a batch. */
static void reconstruct_rows(const stm__pca_group *p, uint32_t t, float *rows)
{
    const float *c = p->centre + 3 * (size_t)t;
    const float *b = p->coeff + (size_t)t * p->k;
    uint32_t r, j;
    for (r = 0; r < p->n; r += 3) {
        rows[r] = c[0];
        rows[r + 1] = c[1];
        rows[r + 2] = c[2];
    }
    for (j = 0; j < p->k; j++) {
        const float *a = p->score + (size_t)j * p->n;
        const float w = b[j];
        for (r = 0; r < p->n; r++)
            rows[r] += a[r] * w;
    }
}

/* Codec 3: frame t of the cached segment, corrections applied (traj.h). */
static stm_status decode_traj_frame(stm_decoder *dec, uint32_t t, float *f)
{
    uint32_t G = dec->seg.num_groups, g, v;
    for (g = 0; g < G; g++) {
        const stm__traj_group *p = &dec->traj[g];
        if (G == 1) {
            stm__traj_reconstruct(p, t, f, dec->traj_scratch);
            continue;
        }
        stm__traj_reconstruct(p, t, dec->row, dec->traj_scratch);
        for (v = 0; v < p->num_vertices; v++)
            memcpy(f + 3 * (size_t)dec->group_vertices[g][v], dec->row + 3 * (size_t)v,
                   3 * sizeof(float));
    }
    if (dec->corr.present) {
        uint32_t chunk = t / dec->corr.chunk_frames, local, e;
        const stm__traj_corr_chunk *cc = &dec->corr_chunk;
        if (dec->corr_cached != (int64_t)chunk) {
            stm_status st = stm__traj_decode_corr_chunk(&dec->mem, &dec->corr, chunk,
                                                        dec->seg.num_frames,
                                                        dec->header.num_vertices,
                                                        &dec->corr_chunk, dec->detail);
            dec->corr_cached = -1;
            if (st != STM_OK)
                return st;
            dec->corr_cached = chunk;
        }
        local = t - chunk * dec->corr.chunk_frames;
        for (e = cc->frame_start[local]; e < cc->frame_start[local + 1]; e++)
            f[cc->index[e]] = stm__traj_apply_corr(f[cc->index[e]], cc->value[e],
                                                   dec->corr.step);
    }
    return STM_OK;
}

/* Decodes `count` frames from segment frame `t0` of the cached segment into xyz. */
static stm_status decode_cached(stm_decoder *dec, uint32_t t0, uint32_t count, float *xyz)
{
    uint32_t G = dec->seg.num_groups, g, i, v;
    size_t frame_floats = 3 * (size_t)dec->header.num_vertices;
    if (dec->seg.codec == STM__CODEC_TRAJ) {
        for (i = 0; i < count; i++) {
            stm_status st = decode_traj_frame(dec, t0 + i, xyz + i * frame_floats);
            if (st != STM_OK)
                return st;
        }
        return STM_OK;
    }
    for (i = 0; i < count; i++) {
        float *f = xyz + i * frame_floats;
        if (G == 1) {
            reconstruct_rows(&dec->groups[0], t0 + i, f);
            continue;
        }
        for (g = 0; g < G; g++) {
            const stm__pca_group *p = &dec->groups[g];
            const uint32_t *verts = dec->group_vertices[g];
            reconstruct_rows(p, t0 + i, dec->row);
            for (v = 0; v < p->n / 3; v++)
                memcpy(f + 3 * (size_t)verts[v], dec->row + 3 * (size_t)v, 3 * sizeof(float));
        }
    }
    return STM_OK;
}

stm_status stm_decoder_read_frames(stm_decoder *dec, uint64_t first, uint64_t count,
                                   float *xyz)
{
    stm_status st = check_open(dec);
    size_t frame_floats;
    if (st != STM_OK)
        return st;
    if (!xyz && count)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "xyz is NULL");
    if (first >= dec->num_frames || count > dec->num_frames - first)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT,
                         "frames %llu..%llu are outside the %llu frames of the stream",
                         (unsigned long long)first, (unsigned long long)(first + count - 1),
                         (unsigned long long)dec->num_frames);
    frame_floats = 3 * (size_t)dec->header.num_vertices;
    while (count > 0) {
        uint32_t s = find_segment(dec, first);
        const segment_entry *e = &dec->segments[s];
        uint32_t t0 = (uint32_t)(first - e->first_frame);
        uint32_t n = (uint32_t)(e->num_frames - t0 < count ? e->num_frames - t0 : count);
        st = ensure_decoded(dec, s);
        if (st != STM_OK)
            return st;
        st = decode_cached(dec, t0, n, xyz);
        if (st != STM_OK)
            return st;
        xyz += n * frame_floats;
        first += n;
        count -= n;
    }
    return STM_OK;
}

stm_status stm_decoder_read_frame(stm_decoder *dec, uint64_t t, float *xyz)
{
    return stm_decoder_read_frames(dec, t, 1, xyz);
}

stm_status stm_decoder_segment_of_frame(const stm_decoder *dec, uint64_t frame,
                                        uint32_t *segment, uint64_t *first_frame,
                                        uint32_t *num_frames)
{
    uint32_t s;
    if (!dec || !segment)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->is_open)
        return STM_ERROR_BAD_STATE;
    if (dec->num_segments == 0 || frame >= dec->num_frames)
        return STM_ERROR_INVALID_ARGUMENT;
    s = find_segment(dec, frame);
    *segment = s;
    if (first_frame)
        *first_frame = dec->segments[s].first_frame;
    if (num_frames)
        *num_frames = dec->segments[s].num_frames;
    return STM_OK;
}

stm_status stm_decoder_segment_info(stm_decoder *dec, uint32_t segment, uint64_t *first_frame,
                                    uint32_t *num_frames, uint64_t *bytes,
                                    uint32_t *segmentation_case, uint32_t *codec,
                                    uint32_t *num_groups)
{
    stm_status st = check_open(dec);
    if (st != STM_OK)
        return st;
    if (segment >= dec->num_segments)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT,
                         "segment %u is outside the %u segments", segment, dec->num_segments);
    if (dec->cached != (int64_t)segment) {
        st = ensure_decoded(dec, segment);
        if (st != STM_OK)
            return st;
    }
    if (first_frame)
        *first_frame = dec->segments[segment].first_frame;
    if (num_frames)
        *num_frames = dec->segments[segment].num_frames;
    if (bytes)
        *bytes = dec->segments[segment].size;
    if (segmentation_case)
        *segmentation_case = dec->seg.seg_case;
    if (codec)
        *codec = dec->seg.codec;
    if (num_groups)
        *num_groups = dec->seg.num_groups;
    return STM_OK;
}

stm_status stm_decoder_segment_group(stm_decoder *dec, uint32_t segment, uint32_t group,
                                     uint32_t *num_vertices, uint32_t *num_components)
{
    stm_status st = stm_decoder_segment_info(dec, segment, NULL, NULL, NULL, NULL, NULL, NULL);
    if (st != STM_OK)
        return st;
    if (group >= dec->seg.num_groups)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT,
                         "group %u is outside the %u groups of segment %u", group,
                         dec->seg.num_groups, segment);
    if (num_vertices)
        *num_vertices = dec->seg.groups[group].num_vertices;
    if (num_components)
        *num_components = dec->seg.groups[group].components;
    return STM_OK;
}

stm_status stm_decoder_segment_labels(stm_decoder *dec, uint32_t segment, uint32_t *labels)
{
    uint32_t v;
    stm_status st;
    if (!labels)
        return dec ? stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "labels is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    st = stm_decoder_segment_info(dec, segment, NULL, NULL, NULL, NULL, NULL, NULL);
    if (st != STM_OK)
        return st;
    for (v = 0; v < dec->header.num_vertices; v++)
        labels[v] = dec->seg.labels ? dec->seg.labels[v] : 0;
    return STM_OK;
}
