/*
 * decoder.c - the random-access decoder.
 *
 * Opening reads the header, checks the connectivity chunk (its cells are decoded on
 * first use) and reads the index (or, in a file cut short, scans the segments:
 * format/container_read.c).  Two things are kept between calls:
 * the parsed segment (its chunk read and CRC-checked, its header and group labels
 * parsed), which the segment queries need, and the decoded segment, which the payload
 * codec of that segment keeps (codec.h) so that stepping through its frames does not
 * decode it again.  The segment queries never decode a payload.
 */
#include "codec.h"
#include "fields/arrays.h"
#include "metrics.h"
#include "format/container.h"

#include <math.h>

/* Payload codec ids a decoder keeps a codec decoder for (codec.c's table). */
#define MAX_CODEC_ID 3

struct stm_decoder {
    stm__mem mem;
    char detail[STM__DETAIL_SIZE];
    int is_open;
    stm__source source;
    stm__header header;
    /* The connectivity: its chunk is read and checked at open, decoded on first use
     * (stm_decoder_get_cells, or a segment whose codec predicts along the mesh), so
     * that opening and the segment queries cost no connectivity decoding. */
    stm__buf conn;                   /* the CONN body until decoded */
    int cells_ready;
    stm__cells cells;
    uint64_t conn_end;               /* end of the CONN chunk */
    uint32_t conn_encoding;          /* its encoding (1..4), kept once the body is freed */
    uint64_t data_start;             /* where the segments start: conn_end, or after REFS */
    /* The reference frame of displacement segments (format 1.2's REFS chunk): its
     * body and parsed header, and once a displacement segment is decoded, the frame
     * itself relative to the origin, in double. */
    stm__buf refs_body;
    stm__segment refs;
    int has_refs;
    double *ref;
    stm__stream_index index;         /* the segments and the frame times */

    /* The parsed segment: its chunk in body, its header in seg (pointers into body). */
    int64_t parsed;                  /* segment index, -1 if none */
    stm__segment seg;
    stm__buf body;

    /* One payload decoder per codec met, created on first use, and the segment the
     * decoded one holds. */
    stm__decoder_env env;
    uint32_t threads;                /* stm_decoder_set_threads(), kept across opens */
    uint8_t *needed;                 /* stm_decoder_set_vertex_subset(), V bytes or NULL */
    uint64_t group_counts[2];        /* stm_decoder_group_counts(): decoded, skipped */
    stm__payload_decoder *codecs[MAX_CODEC_ID + 1];
    int64_t decoded;                 /* segment index, -1 if none */
    stm__payload_decoder *decoded_by;
    double origin[3];                /* the decoded segment's origin (format 1.2) */
    int displaced;                   /* 1: the decoded segment adds dec->ref */
    float *scratch;                  /* one frame, for stm_decoder_read_frames_f64 */

    /* Arrays (format 1.3): the directory, where each static array's ASTA chunk is, the
     * AVAR body of one segment with where each array's record sits in it, and per
     * array a cursor that decodes its frames of one segment forward. */
    stm__array_decl *arrays;
    uint32_t num_arrays;
    int has_varying;
    uint64_t *asta;                  /* per array: its ASTA chunk's offset, 0 if none */
    stm__buf avar, asta_body;
    int64_t avar_segment;            /* the segment avar holds, -1 if none */
    size_t *avar_at;                 /* per array: its record's offset in avar */
    stm__array_cursor *cursors;
    int64_t *cursor_segment;         /* per array: its cursor's segment, -1 if none */
    stm__array_mesh mesh;            /* the mesh order, built for the first block that
                                      * uses it */
    int mesh_ready;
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
    dec->parsed = -1;
    dec->decoded = -1;
    stm__buf_init(&dec->body, &dec->mem);
    stm__buf_init(&dec->conn, &dec->mem);
    stm__buf_init(&dec->refs_body, &dec->mem);
    stm__buf_init(&dec->avar, &dec->mem);
    stm__buf_init(&dec->asta_body, &dec->mem);
    dec->avar_segment = -1;
    dec->threads = 1;
    dec->env.threads = 1;
    *out = dec;
    return STM_OK;
}

stm_status stm_decoder_set_threads(stm_decoder *dec, uint32_t threads)
{
    if (!dec)
        return STM_ERROR_INVALID_ARGUMENT;
    if (threads == 0)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT,
                         "the decoder needs at least 1 thread");
    dec->threads = threads;
    dec->env.threads = threads; /* the payload decoders read it through env */
    return STM_OK;
}

static void drop_parsed(stm_decoder *dec)
{
    stm__segment_free(&dec->mem, &dec->seg);
    memset(&dec->seg, 0, sizeof(dec->seg));
    dec->parsed = -1;
}

static void drop_cursors(stm_decoder *dec)
{
    uint32_t i;
    for (i = 0; dec->cursors && i < dec->num_arrays; i++) {
        if (dec->cursor_segment[i] >= 0)
            stm__array_cursor_free(&dec->cursors[i]);
        dec->cursor_segment[i] = -1;
    }
}

static void close_arrays(stm_decoder *dec)
{
    drop_cursors(dec);
    stm__array_mesh_free(&dec->mem, &dec->mesh);
    dec->mesh_ready = 0;
    stm__free(&dec->mem, dec->arrays);
    stm__free(&dec->mem, dec->asta);
    stm__free(&dec->mem, dec->avar_at);
    stm__free(&dec->mem, dec->cursors);
    stm__free(&dec->mem, dec->cursor_segment);
    dec->arrays = NULL;
    dec->asta = NULL;
    dec->avar_at = NULL;
    dec->cursors = NULL;
    dec->cursor_segment = NULL;
    dec->num_arrays = 0;
    dec->has_varying = 0;
    dec->avar_segment = -1;
    stm__buf_free(&dec->avar);
    stm__buf_init(&dec->avar, &dec->mem);
    stm__buf_free(&dec->asta_body);
    stm__buf_init(&dec->asta_body, &dec->mem);
}

static void close_stream(stm_decoder *dec)
{
    uint32_t c;
    drop_parsed(dec);
    for (c = 0; c <= MAX_CODEC_ID; c++)
        if (dec->codecs[c]) {
            dec->codecs[c]->ops->decoder_free(dec->codecs[c]);
            dec->codecs[c] = NULL;
        }
    dec->decoded = -1;
    dec->decoded_by = NULL;
    stm__free(&dec->mem, dec->scratch);
    dec->scratch = NULL;
    stm__source_close(&dec->source);
    stm__cells_free(&dec->mem, &dec->cells);
    dec->cells_ready = 0;
    stm__buf_free(&dec->conn);
    stm__buf_init(&dec->conn, &dec->mem);
    stm__stream_index_free(&dec->mem, &dec->index);
    dec->data_start = 0;
    dec->conn_end = 0;
    dec->conn_encoding = 0;
    if (dec->has_refs)
        stm__segment_free(&dec->mem, &dec->refs);
    dec->has_refs = 0;
    stm__buf_free(&dec->refs_body);
    stm__buf_init(&dec->refs_body, &dec->mem);
    stm__free(&dec->mem, dec->ref);
    dec->ref = NULL;
    close_arrays(dec);
    stm__free(&dec->mem, dec->needed);
    dec->needed = NULL;
    dec->env.needed = NULL;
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
    stm__buf_free(&dec->conn);
    stm__buf_free(&dec->avar);
    stm__buf_free(&dec->asta_body);
    stm__free(&mem, dec);
}

const char *stm_decoder_error_detail(const stm_decoder *dec)
{
    return dec ? dec->detail : "";
}

/* The header's vertex count against the first segment: its codec bounds the vertices a
 * chunk of its size can hold (codec.h), so a header claiming more is corrupt before any
 * caller sizes a frame buffer by it.  Reads 8 bytes (the segment's index and codec id,
 * not yet CRC-checked: a wrong codec id only makes the check looser or stricter for a
 * chunk that fails its CRC anyway when it is read). */
static stm_status check_vertex_count(stm_decoder *dec)
{
    uint8_t head[8];
    const stm__codec_ops *ops;
    const stm__index_entry *e;
    char ignored[STM__DETAIL_SIZE];
    if (dec->index.num_segments == 0)
        return STM_OK;
    e = &dec->index.segments[0];
    if (e->size < STM__CHUNK_HEADER + sizeof(head) ||
        stm__source_read(&dec->source, e->offset + STM__CHUNK_HEADER, head, sizeof(head),
                         ignored) != STM_OK)
        return STM_OK; /* reading the segment will say what is wrong with it */
    ops = stm__codec_find(stm__get_u32(head + 4));
    if (ops && dec->header.num_vertices > ops->max_vertices(e->size))
        return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                         "the header's %u vertices cannot be coded in the first segment's "
                         "%llu bytes",
                         (unsigned)dec->header.num_vertices, (unsigned long long)e->size);
    return STM_OK;
}

/* The REFS chunk at `offset` (format 1.2): read, checked and parsed now, decoded with
 * the first displacement segment.  A stream cut inside it has no segment (has_refs
 * stays 0). */
static stm_status read_refs(stm_decoder *dec, uint64_t offset, uint64_t size, uint32_t crc)
{
    stm_status st = stm__read_chunk_body(&dec->source, offset, size, crc, &dec->refs_body,
                                         dec->detail);
    if (st == STM_ERROR_TRUNCATED && !stm__has_valid_trailer(&dec->source))
        return STM_OK; /* cut inside the reference: a stream without segments */
    if (st == STM_OK && dec->refs_body.size >= 8) {
        /* The header's vertex count against the chunk, as for the first segment. */
        const stm__codec_ops *ops = stm__codec_find(stm__get_u32(dec->refs_body.data + 4));
        if (ops && ops->max_vertices(size) < dec->header.num_vertices)
            return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                             "the header's %u vertices cannot be coded in the reference "
                             "frame's %llu bytes",
                             (unsigned)dec->header.num_vertices, (unsigned long long)size);
    }
    if (st == STM_OK)
        st = stm__parse_segment(&dec->mem, dec->refs_body.data, dec->refs_body.size,
                                dec->header.minor, dec->header.num_vertices,
                                stm__codec_group_fits, &dec->refs, dec->detail);
    if (st == STM_OK && (dec->refs.num_frames != 1 || !dec->refs.record.present ||
                         (dec->refs.record.placement & STM__PLACE_DISPLACEMENT))) {
        stm__segment_free(&dec->mem, &dec->refs);
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT, "the reference frame is invalid");
    }
    if (st != STM_OK)
        return st == STM_ERROR_TRUNCATED ? STM_ERROR_CORRUPT : st;
    dec->has_refs = 1;
    return STM_OK;
}

/* The ARRD chunk at `offset` (format 1.3).  *cut is set for a stream cut inside it
 * (then it has no segment). */
static stm_status read_directory(stm_decoder *dec, uint64_t offset, uint64_t size,
                                 uint32_t crc, int *cut)
{
    uint32_t i;
    stm_status st = stm__read_chunk_body(&dec->source, offset, size, crc, &dec->asta_body,
                                         dec->detail);
    *cut = 0;
    if (st == STM_ERROR_TRUNCATED && !stm__has_valid_trailer(&dec->source)) {
        *cut = 1;
        return STM_OK;
    }
    if (st == STM_OK)
        st = stm__arrays_parse_directory(&dec->mem, dec->asta_body.data, dec->asta_body.size,
                                         dec->header.num_vertices, dec->header.num_cells,
                                         &dec->arrays, &dec->num_arrays, dec->detail);
    dec->asta_body.size = 0;
    if (st != STM_OK)
        return st == STM_ERROR_TRUNCATED ? STM_ERROR_CORRUPT : st;
    dec->asta = (uint64_t *)stm__calloc_array(&dec->mem, dec->num_arrays, sizeof(uint64_t));
    dec->avar_at = (size_t *)stm__calloc_array(&dec->mem, dec->num_arrays, sizeof(size_t));
    dec->cursors = (stm__array_cursor *)stm__calloc_array(&dec->mem, dec->num_arrays,
                                                          sizeof(stm__array_cursor));
    dec->cursor_segment = (int64_t *)stm__alloc_array(&dec->mem, dec->num_arrays,
                                                      sizeof(int64_t));
    if (!dec->asta || !dec->avar_at || !dec->cursors || !dec->cursor_segment)
        return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (arrays)");
    for (i = 0; i < dec->num_arrays; i++)
        dec->cursor_segment[i] = -1;
    dec->has_varying = stm__arrays_any_varying(dec->arrays, dec->num_arrays);
    return STM_OK;
}

/* The chunks between CONN and the first segment: REFS (format 1.2), ARRD and the ASTA
 * chunks (1.3), in the order the encoder writes them; the segments start after them. */
static stm_status read_preamble(stm_decoder *dec)
{
    uint64_t offset = dec->conn_end;
    int seen_directory = 0;
    for (;;) {
        uint32_t tag, crc;
        uint64_t size;
        char scratch[STM__DETAIL_SIZE];
        stm_status st = stm__read_chunk_header(&dec->source, offset, &tag, &size, &crc,
                                               scratch);
        if (st != STM_OK)
            break; /* nothing more (or cut): segments start here */
        if (tag == STM__TAG_REFS && !dec->has_refs) {
            st = read_refs(dec, offset, size, crc);
            if (st != STM_OK)
                return st;
            if (!dec->has_refs)
                break;
        } else if (dec->header.minor >= 3 && tag == STM__TAG_ARRD && !seen_directory) {
            int cut;
            st = read_directory(dec, offset, size, crc, &cut);
            if (st != STM_OK)
                return st;
            if (cut)
                break;
            seen_directory = 1;
        } else if (seen_directory && tag == STM__TAG_ASTA) {
            uint8_t head[8];
            uint32_t a;
            if (size > dec->source.size - offset - STM__CHUNK_HEADER ||
                size < sizeof(head) ||
                stm__source_read(&dec->source, offset + STM__CHUNK_HEADER, head, sizeof(head),
                                 scratch) != STM_OK)
                break; /* cut inside it: no segment follows */
            a = stm__get_u32(head);
            if (a >= dec->num_arrays || !(dec->arrays[a].flags & STM_ARRAY_STATIC) ||
                dec->asta[a] || stm__get_u32(head + 4))
                return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                                 "a static array chunk names array %u, which is not a static "
                                 "array or has its values already",
                                 a);
            dec->asta[a] = offset;
        } else {
            break;
        }
        offset += STM__CHUNK_HEADER + size;
    }
    dec->data_start = offset;
    return STM_OK;
}

/* 1 if the AVAR chunk of segment s is all in the stream (for a stream cut short). */
static int avar_complete(const stm_decoder *dec, uint32_t s)
{
    const stm__index_entry *e = &dec->index.segments[s];
    uint32_t tag, crc;
    uint64_t size;
    char scratch[STM__DETAIL_SIZE];
    return stm__read_chunk_header(&dec->source, e->offset + e->size, &tag, &size, &crc,
                                  scratch) == STM_OK &&
           tag == STM__TAG_AVAR &&
           size <= dec->source.size - (e->offset + e->size) - STM__CHUNK_HEADER;
}

/* After the index: every static array has its values once a segment exists, and in a
 * stream cut short the last segment counts only with its arrays' chunk. */
static stm_status check_arrays(stm_decoder *dec)
{
    uint32_t i;
    if (!dec->num_arrays || dec->index.num_segments == 0)
        return STM_OK;
    for (i = 0; i < dec->num_arrays; i++)
        if ((dec->arrays[i].flags & STM_ARRAY_STATIC) && !dec->asta[i])
            return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                             "static array \"%s\" has no values", dec->arrays[i].name);
    if (dec->index.truncated && dec->has_varying &&
        !avar_complete(dec, dec->index.num_segments - 1)) {
        const stm__index_entry *e = &dec->index.segments[dec->index.num_segments - 1];
        dec->index.num_frames -= e->num_frames;
        dec->index.num_segments--;
        stm__fail(dec->detail, STM_OK,
                  "the stream has no index (cut short): %u complete segments, %llu frames "
                  "recovered",
                  dec->index.num_segments, (unsigned long long)dec->index.num_frames);
    }
    return STM_OK;
}

static stm_status open_stream(stm_decoder *dec)
{
    stm_status st;
    dec->detail[0] = 0;
    st = stm__read_header(&dec->source, &dec->mem, &dec->header, dec->detail);
    if (st == STM_OK) {
        st = stm__read_conn_chunk(&dec->source, dec->header.header_size, &dec->header,
                                  &dec->conn, &dec->conn_end, dec->detail);
        if (st == STM_ERROR_TRUNCATED && stm__has_valid_trailer(&dec->source))
            st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                           "the connectivity chunk runs past the end of a complete stream");
        dec->data_start = dec->conn_end;
        if (st == STM_OK) /* checked by stm__read_conn_chunk: 1..4, 16 bytes or more */
            dec->conn_encoding = stm__get_u32(dec->conn.data);
    }
    if (st == STM_OK && dec->header.minor >= 2)
        st = read_preamble(dec);
    if (st == STM_OK)
        st = stm__read_stream_index(&dec->source, &dec->mem, dec->header.minor, dec->data_start,
                                    dec->header.num_vertices, stm__codec_group_fits,
                                    &dec->body, &dec->index, dec->detail);
    if (st == STM_OK)
        st = check_arrays(dec);
    if (st == STM_OK)
        st = check_vertex_count(dec);
    if (st != STM_OK) {
        char keep[STM__DETAIL_SIZE];
        memcpy(keep, dec->detail, sizeof(keep));
        close_stream(dec);
        memcpy(dec->detail, keep, sizeof(keep));
        return st;
    }
    dec->env.mem = &dec->mem;
    dec->env.num_vertices = dec->header.num_vertices;
    dec->env.format_minor = dec->header.minor;
    dec->env.cells = &dec->cells;
    dec->env.threads = dec->threads;
    dec->env.needed = NULL;
    dec->group_counts[0] = dec->group_counts[1] = 0;
    dec->env.group_counts = dec->group_counts;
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
    return dec && dec->is_open ? dec->index.truncated : 0;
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
    return dec && dec->is_open ? dec->index.num_frames : 0;
}

size_t stm_decoder_num_cells(const stm_decoder *dec)
{
    /* The header's counts, which the decoded cells must match (stm__decode_conn). */
    return dec && dec->is_open ? (size_t)dec->header.num_cells : 0;
}

size_t stm_decoder_connectivity_size(const stm_decoder *dec)
{
    return dec && dec->is_open ? (size_t)dec->header.connectivity_size : 0;
}

/* Decodes the connectivity on first use. */
static stm_status ensure_cells(stm_decoder *dec)
{
    stm_status st;
    if (dec->cells_ready)
        return STM_OK;
    st = stm__decode_conn(&dec->mem, &dec->header, &dec->conn, &dec->cells, dec->detail);
    if (st != STM_OK) {
        char why[STM__DETAIL_SIZE];
        memcpy(why, dec->detail, sizeof(why));
        return st == STM_ERROR_OUT_OF_MEMORY
                   ? st
                   : stm__fail(dec->detail, STM_ERROR_CORRUPT,
                               "the connectivity does not decode: %.200s", why);
    }
    dec->cells_ready = 1;
    stm__buf_free(&dec->conn);
    stm__buf_init(&dec->conn, &dec->mem);
    return STM_OK;
}

uint64_t stm_decoder_connectivity_bytes(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->conn_end - dec->header.header_size : 0;
}

uint32_t stm_decoder_connectivity_encoding(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->conn_encoding : 0;
}

static stm_status check_open(stm_decoder *dec)
{
    if (!dec)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->is_open)
        return stm__fail(dec->detail, STM_ERROR_BAD_STATE, "no stream is open");
    return STM_OK;
}

stm_status stm_decoder_set_vertex_subset(stm_decoder *dec, size_t count, const uint32_t *ids)
{
    stm_status st = check_open(dec);
    uint8_t *needed = NULL;
    size_t i;
    if (st != STM_OK)
        return st;
    if (count && !ids)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "ids is NULL");
    for (i = 0; i < count; i++)
        if (ids[i] >= dec->header.num_vertices)
            return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT,
                             "vertex %u (entry %zu) is beyond the %u vertices", ids[i], i,
                             dec->header.num_vertices);
    if (count) {
        needed = (uint8_t *)stm__calloc_array(&dec->mem, (size_t)dec->header.num_vertices + 1, 1);
        if (!needed)
            return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (subset)");
        for (i = 0; i < count; i++)
            needed[ids[i]] = 1;
    }
    stm__free(&dec->mem, dec->needed);
    dec->needed = needed;
    dec->env.needed = needed;
    dec->decoded = -1; /* decoded for the old subset */
    dec->decoded_by = NULL;
    return STM_OK;
}

stm_status stm_decoder_group_counts(const stm_decoder *dec, uint64_t *decoded,
                                    uint64_t *skipped)
{
    if (!dec)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->is_open)
        return STM_ERROR_BAD_STATE;
    if (decoded)
        *decoded = dec->group_counts[0];
    if (skipped)
        *skipped = dec->group_counts[1];
    return STM_OK;
}

stm_status stm_decoder_get_cells(const stm_decoder *dec, uint8_t *cell_types,
                                 uint32_t *cell_offsets, uint32_t *connectivity)
{
    /* The connectivity is decoded on the first call (stm.h): one object per thread,
     * so the decoder may change inside this const call. */
    stm_decoder *d = (stm_decoder *)dec;
    stm_status st;
    size_t n;
    if (!dec || !dec->is_open)
        return dec ? STM_ERROR_BAD_STATE : STM_ERROR_INVALID_ARGUMENT;
    if ((st = ensure_cells(d)) != STM_OK)
        return st;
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
    if (dec->index.num_frames)
        memcpy(times, dec->index.times, (size_t)dec->index.num_frames * sizeof(double));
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
    if (i < 0)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->header.has_param[i]) {
        /* Parameters after format 1.1 are recorded only when set (docs/format.md). */
        if (stm__param_table[i].record != STM__RECORD_IF_SET)
            return STM_ERROR_INVALID_ARGUMENT;
        *value = stm__param_table[i].default_value;
        return STM_OK;
    }
    *value = dec->header.params.value[i];
    return STM_OK;
}

uint32_t stm_decoder_num_segments(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->index.num_segments : 0;
}

/* Reads, checks and parses segment s into dec->seg (its payload not decoded). */
static stm_status ensure_parsed(stm_decoder *dec, uint32_t s)
{
    const stm__index_entry *e = &dec->index.segments[s];
    uint32_t tag, crc;
    uint64_t body_size;
    stm_status st;
    if (dec->parsed == (int64_t)s)
        return STM_OK;
    drop_parsed(dec);
    st = stm__read_chunk_header(&dec->source, e->offset, &tag, &body_size, &crc, dec->detail);
    if (st == STM_OK && (tag != STM__TAG_SEGM || STM__CHUNK_HEADER + body_size != e->size))
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT, "segment %u: the chunk is not where "
                       "the index says", s);
    if (st == STM_OK)
        st = stm__read_chunk_body(&dec->source, e->offset, body_size, crc, &dec->body,
                                  dec->detail);
    if (st == STM_OK)
        st = stm__parse_segment(&dec->mem, dec->body.data, dec->body.size, dec->header.minor,
                                dec->header.num_vertices, stm__codec_group_fits, &dec->seg,
                                dec->detail);
    if (st == STM_OK && (dec->seg.first_frame != e->first_frame ||
                         dec->seg.num_frames != e->num_frames || dec->seg.index != s)) {
        stm__segment_free(&dec->mem, &dec->seg);
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                       "segment %u disagrees with the index", s);
    }
    if (st == STM_OK) {
        /* The frame times too: the index gave them to the caller already. */
        uint32_t i;
        for (i = 0; i < dec->seg.num_frames; i++)
            if (stm__segment_time(&dec->seg, i) !=
                dec->index.times[e->first_frame + i])
                break;
        if (i < dec->seg.num_frames) {
            stm__segment_free(&dec->mem, &dec->seg);
            st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                           "segment %u: the time of its frame %u disagrees with the index", s,
                           i);
        }
    }
    if (st == STM_ERROR_TRUNCATED)
        st = STM_ERROR_CORRUPT; /* the index promised these bytes */
    if (st != STM_OK) {
        memset(&dec->seg, 0, sizeof(dec->seg));
        return st;
    }
    dec->parsed = s;
    return STM_OK;
}

/* The reference frame of displacement segments, decoded once with the payload decoder
 * of their codec (which then holds nothing: the segment is decoded next). */
static stm_status decode_reference(stm_decoder *dec, stm__payload_decoder *d,
                                   const stm__codec_ops *ops)
{
    size_t n = 3 * (size_t)dec->header.num_vertices, i;
    float *frame;
    stm_status st;
    if (!dec->has_refs)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                         "segment %u is a displacement, but the stream has no reference frame",
                         dec->seg.index);
    if (dec->refs.codec != ops->id)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                         "the reference frame's codec %u differs from segment %u's",
                         dec->refs.codec, dec->seg.index);
    frame = (float *)stm__alloc_array(&dec->mem, n, sizeof(float));
    dec->ref = (double *)stm__alloc_array(&dec->mem, n, sizeof(double));
    if (!frame || !dec->ref) {
        stm__free(&dec->mem, frame);
        stm__free(&dec->mem, dec->ref);
        dec->ref = NULL;
        return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (reference)");
    }
    /* The reference is kept for every later subset: decoded whole. */
    dec->env.needed = NULL;
    st = d->ops->decode_segment(d, &dec->refs, dec->detail);
    if (st == STM_OK)
        st = d->ops->read_frames(d, 0, 1, frame, dec->detail);
    dec->env.needed = dec->needed;
    if (st == STM_OK)
        for (i = 0; i < n; i++) /* relative to its own origin, then to the segments' */
            dec->ref[i] = (double)frame[i] + dec->refs.record.origin[i % 3];
    stm__free(&dec->mem, frame);
    if (st != STM_OK) {
        stm__free(&dec->mem, dec->ref);
        dec->ref = NULL;
    }
    return st;
}

/* Makes segment s the decoded one, with the payload decoder of its codec. */
static stm_status ensure_decoded(stm_decoder *dec, uint32_t s)
{
    const stm__codec_ops *ops;
    stm__payload_decoder **slot;
    stm_status st;
    if (dec->decoded == (int64_t)s)
        return STM_OK;
    st = ensure_parsed(dec, s);
    if (st != STM_OK)
        return st;
    ops = stm__codec_find(dec->seg.codec);
    if (!ops || ops->id > MAX_CODEC_ID)
        return stm__fail(dec->detail, STM_ERROR_UNSUPPORTED,
                         "segment %u uses payload codec %u, unknown to this version",
                         dec->seg.index, dec->seg.codec);
    if (ops->needs_cells && (st = ensure_cells(dec)) != STM_OK)
        return st;
    slot = &dec->codecs[ops->id];
    if (!*slot) {
        st = ops->decoder_create(ops, &dec->env, slot, dec->detail);
        if (st != STM_OK)
            return st;
    }
    /* The decoder replaces what it kept: nothing is decoded until this succeeds. */
    dec->decoded = -1;
    dec->decoded_by = NULL;
    if ((dec->seg.record.placement & STM__PLACE_DISPLACEMENT) && !dec->ref) {
        st = decode_reference(dec, *slot, ops);
        if (st != STM_OK)
            return st;
    }
    st = (*slot)->ops->decode_segment(*slot, &dec->seg, dec->detail);
    if (st != STM_OK)
        return st;
    dec->decoded = s;
    dec->decoded_by = *slot;
    memcpy(dec->origin, dec->seg.record.origin, sizeof(dec->origin));
    dec->displaced = (dec->seg.record.placement & STM__PLACE_DISPLACEMENT) != 0;
    return STM_OK;
}

static uint32_t find_segment(const stm_decoder *dec, uint64_t t)
{
    uint32_t lo = 0, hi = dec->index.num_segments - 1;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo + 1) / 2;
        if (dec->index.segments[mid].first_frame <= t)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

/* 1 if an origin is well within float32's range (a float32 read of a segment beyond
 * it would give infinities). */
static int within_float(const double origin[3])
{
    return fabs(origin[0]) < 1e38 && fabs(origin[1]) < 1e38 && fabs(origin[2]) < 1e38;
}

/* Adds the decoded segment's origin (and for a displacement segment the reference
 * frame, which holds the reference's own origin) to n frames, in double, rounding
 * once to float32. */
static void place_frames(const stm_decoder *dec, float *xyz, uint32_t n, size_t frame_floats)
{
    const double o0 = dec->origin[0], o1 = dec->origin[1], o2 = dec->origin[2];
    size_t f, i;
    if (!dec->displaced) {
        for (i = 0; i < n * frame_floats; i += 3) {
            xyz[i] = (float)((double)xyz[i] + o0);
            xyz[i + 1] = (float)((double)xyz[i + 1] + o1);
            xyz[i + 2] = (float)((double)xyz[i + 2] + o2);
        }
        return;
    }
    for (f = 0; f < n; f++) {
        float *x = xyz + f * frame_floats;
        const double d0 = o0 - dec->refs.record.origin[0], d1 = o1 - dec->refs.record.origin[1],
                     d2 = o2 - dec->refs.record.origin[2];
        for (i = 0; i < frame_floats; i += 3) {
            x[i] = (float)((double)x[i] + dec->ref[i] + d0);
            x[i + 1] = (float)((double)x[i + 1] + dec->ref[i + 1] + d1);
            x[i + 2] = (float)((double)x[i + 2] + dec->ref[i + 2] + d2);
        }
    }
}

/* The frames of stm_decoder_read_frames (xyz32) or _f64 (xyz64): the codec's frames
 * relative to each segment's origin, plus the origin in double. */
static stm_status read_frames(stm_decoder *dec, uint64_t first, uint64_t count, float *xyz32,
                              double *xyz64)
{
    stm_status st = check_open(dec);
    size_t frame_floats, i;
    if (st != STM_OK)
        return st;
    if (!xyz32 && !xyz64 && count)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "xyz is NULL");
    if (first >= dec->index.num_frames || count > dec->index.num_frames - first)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT,
                         "frames %llu..%llu are outside the %llu frames of the stream",
                         (unsigned long long)first, (unsigned long long)(first + count - 1),
                         (unsigned long long)dec->index.num_frames);
    frame_floats = 3 * (size_t)dec->header.num_vertices;
    if (xyz64 && !dec->scratch) {
        dec->scratch = (float *)stm__alloc_array(&dec->mem, frame_floats, sizeof(float));
        if (!dec->scratch)
            return stm__fail(dec->detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (a frame)");
    }
    while (count > 0) {
        uint32_t s = find_segment(dec, first);
        const stm__index_entry *e = &dec->index.segments[s];
        uint32_t t0 = (uint32_t)(first - e->first_frame);
        uint32_t n = (uint32_t)(e->num_frames - t0 < count ? e->num_frames - t0 : count);
        int placed;
        st = ensure_decoded(dec, s);
        if (st != STM_OK)
            return st;
        placed = dec->origin[0] != 0 || dec->origin[1] != 0 || dec->origin[2] != 0;
        if (xyz32) {
            st = dec->decoded_by->ops->read_frames(dec->decoded_by, t0, n, xyz32, dec->detail);
            if (st != STM_OK)
                return st;
            if ((placed && !within_float(dec->origin)) ||
                (dec->displaced && !within_float(dec->refs.record.origin)))
                return stm__fail(dec->detail, STM_ERROR_UNSUPPORTED,
                                 "segment %u lies beyond float32's range (origin %g, %g, %g): "
                                 "read it with stm_decoder_read_frames_f64",
                                 s, dec->origin[0], dec->origin[1], dec->origin[2]);
            if (dec->displaced || placed)
                place_frames(dec, xyz32, n, frame_floats);
            xyz32 += n * frame_floats;
        } else {
            uint32_t t;
            for (t = 0; t < n; t++) {
                st = dec->decoded_by->ops->read_frames(dec->decoded_by, t0 + t, 1,
                                                       dec->scratch, dec->detail);
                if (st != STM_OK)
                    return st;
                if (dec->displaced)
                    for (i = 0; i < frame_floats; i++)
                        xyz64[i] = (double)dec->scratch[i] + dec->ref[i] +
                                   (dec->origin[i % 3] - dec->refs.record.origin[i % 3]);
                else
                    for (i = 0; i < frame_floats; i++)
                        xyz64[i] = (double)dec->scratch[i] + dec->origin[i % 3];
                xyz64 += frame_floats;
            }
        }
        first += n;
        count -= n;
    }
    return STM_OK;
}

stm_status stm_decoder_read_frames(stm_decoder *dec, uint64_t first, uint64_t count,
                                   float *xyz)
{
    return read_frames(dec, first, count, xyz, NULL);
}

stm_status stm_decoder_read_frames_f64(stm_decoder *dec, uint64_t first, uint64_t count,
                                       double *xyz)
{
    return read_frames(dec, first, count, NULL, xyz);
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
    if (dec->index.num_segments == 0 || frame >= dec->index.num_frames)
        return STM_ERROR_INVALID_ARGUMENT;
    s = find_segment(dec, frame);
    *segment = s;
    if (first_frame)
        *first_frame = dec->index.segments[s].first_frame;
    if (num_frames)
        *num_frames = dec->index.segments[s].num_frames;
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
    if (segment >= dec->index.num_segments)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT,
                         "segment %u is outside the %u segments", segment,
                         dec->index.num_segments);
    st = ensure_parsed(dec, segment);
    if (st != STM_OK)
        return st;
    if (first_frame)
        *first_frame = dec->index.segments[segment].first_frame;
    if (num_frames)
        *num_frames = dec->index.segments[segment].num_frames;
    if (bytes)
        *bytes = dec->index.segments[segment].size;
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

unsigned stm_decoder_input_precision(stm_decoder *dec)
{
    if (!dec || !dec->is_open)
        return 0;
    if (dec->index.num_segments == 0 || ensure_parsed(dec, 0) != STM_OK)
        return 32;
    return dec->seg.record.placement & STM__PLACE_FLOAT64 ? 64 : 32;
}

/* Adds the record of the parsed segment to `stats`. */
static void add_record(const stm__segment *seg, stm_error_stats *stats)
{
    const stm__segment_record *r = &seg->record;
    if (!r->present) {
        stats->recorded = 0;
        stats->num_frames += seg->num_frames;
        return;
    }
    stm__stats_add(stats, r->kg_num, r->kg_den, r->max_error, r->motion_num, r->motion_den,
                   r->sted, seg->num_frames, r->missed);
}

stm_status stm_decoder_segment_stats(stm_decoder *dec, uint32_t segment,
                                     stm_error_stats *stats)
{
    stm_status st;
    if (!stats)
        return dec ? stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "stats is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    st = stm_decoder_segment_info(dec, segment, NULL, NULL, NULL, NULL, NULL, NULL);
    if (st != STM_OK)
        return st;
    stm__stats_start(stats);
    add_record(&dec->seg, stats);
    stm__stats_finish(stats);
    return STM_OK;
}

stm_status stm_decoder_stats(stm_decoder *dec, stm_error_stats *stats)
{
    stm_status st = check_open(dec);
    uint32_t s;
    if (st != STM_OK)
        return st;
    if (!stats)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "stats is NULL");
    stm__stats_start(stats);
    for (s = 0; s < dec->index.num_segments; s++) {
        st = stm_decoder_segment_info(dec, s, NULL, NULL, NULL, NULL, NULL, NULL);
        if (st != STM_OK)
            return st;
        add_record(&dec->seg, stats);
    }
    stm__stats_finish(stats);
    return STM_OK;
}

stm_status stm_decoder_segment_origin(stm_decoder *dec, uint32_t segment, double origin[3])
{
    stm_status st;
    if (!origin)
        return dec ? stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "origin is NULL")
                   : STM_ERROR_INVALID_ARGUMENT;
    st = stm_decoder_segment_info(dec, segment, NULL, NULL, NULL, NULL, NULL, NULL);
    if (st != STM_OK)
        return st;
    memcpy(origin, dec->seg.record.origin, 3 * sizeof(double));
    return STM_OK;
}

/* ---- arrays (format 1.3) ---- */

uint32_t stm_decoder_num_arrays(const stm_decoder *dec)
{
    return dec && dec->is_open ? dec->num_arrays : 0;
}

stm_status stm_decoder_array_info(const stm_decoder *dec, uint32_t index, stm_array_info *info)
{
    const stm__array_decl *d;
    if (!dec || !info)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->is_open)
        return STM_ERROR_BAD_STATE;
    if (index >= dec->num_arrays)
        return STM_ERROR_INVALID_ARGUMENT;
    d = &dec->arrays[index];
    info->name = d->name;
    info->association = d->association;
    info->dtype = d->dtype;
    info->components = d->components;
    info->flags = d->flags;
    info->max_error = d->max_error;
    info->max_error_rel = d->max_error_rel;
    info->reference_range = d->reference_range;
    info->num_tuples = d->num_tuples;
    return STM_OK;
}

stm_status stm_decoder_find_array(const stm_decoder *dec, const char *name,
                                  stm_association association, uint32_t *index)
{
    uint32_t i;
    if (!dec || !name || !index)
        return STM_ERROR_INVALID_ARGUMENT;
    if (!dec->is_open)
        return STM_ERROR_BAD_STATE;
    for (i = 0; i < dec->num_arrays; i++)
        if (dec->arrays[i].association == association && strcmp(dec->arrays[i].name, name) == 0) {
            *index = i;
            return STM_OK;
        }
    return STM_ERROR_INVALID_ARGUMENT;
}

static stm__array_shape array_shape(const stm__array_decl *d, uint32_t num_frames)
{
    stm__array_shape shape;
    shape.dtype = d->dtype;
    shape.components = d->components;
    shape.num_tuples = d->num_tuples;
    shape.num_frames = num_frames;
    shape.mesh = NULL;
    return shape;
}

/* Starts a cursor on a block; a point-data block coded along the mesh gets the mesh
 * order, built from the cells on first need (as the encoder built it). */
static stm_status start_cursor(stm_decoder *dec, stm__array_cursor *cur, const stm__array_decl *d,
                               uint32_t num_frames, const stm__array_record *r)
{
    stm__array_shape shape = array_shape(d, num_frames);
    if (d->association == STM_POINT_DATA &&
        stm__array_block_uses_mesh(r->block, (size_t)r->block_size)) {
        if (!stm__array_mesh_row_fits((size_t)r->block_size,
                                      (double)shape.num_tuples * shape.components))
            return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                             "array \"%s\": a block of %zu bytes cannot hold %llu points",
                             d->name, (size_t)r->block_size,
                             (unsigned long long)shape.num_tuples);
        if (!dec->mesh_ready) {
            stm__graph graph;
            stm_status st = ensure_cells(dec);
            if (st != STM_OK)
                return st;
            memset(&graph, 0, sizeof(graph));
            st = stm__graph_build(&dec->mem, &graph, dec->header.num_vertices,
                                  dec->cells.num_cells, dec->cells.types, dec->cells.offsets,
                                  dec->cells.points);
            if (st == STM_OK && graph.num_edges)
                st = stm__array_mesh_build(&dec->mem, &graph, &dec->cells, &dec->mesh);
            stm__graph_free(&dec->mem, &graph);
            if (st != STM_OK)
                return stm__fail(dec->detail, st, "out of memory (mesh order)");
            dec->mesh_ready = 1;
        }
        if (dec->mesh.n)
            shape.mesh = &dec->mesh;
    }
    /* The header's version: residual model 1 is corrupt in a file older than 1.8. */
    return stm__array_cursor_open(cur, &dec->mem, &shape, r->block, (size_t)r->block_size,
                                  dec->header.minor, dec->detail);
}

/* Reads static array a's ASTA chunk into asta_body and parses its record. */
static stm_status read_static(stm_decoder *dec, uint32_t a, stm__array_record *r)
{
    uint32_t tag, crc;
    uint64_t size;
    stm__cursor c;
    stm_status st;
    if (!dec->asta[a])
        return stm__fail(dec->detail, STM_ERROR_CORRUPT, "static array \"%s\" has no values",
                         dec->arrays[a].name);
    st = stm__read_chunk_header(&dec->source, dec->asta[a], &tag, &size, &crc, dec->detail);
    if (st == STM_OK)
        st = stm__read_chunk_body(&dec->source, dec->asta[a], size, crc, &dec->asta_body,
                                  dec->detail);
    if (st != STM_OK)
        return st == STM_ERROR_TRUNCATED ? STM_ERROR_CORRUPT : st;
    c.p = dec->asta_body.data + 8;
    c.left = dec->asta_body.size - 8;
    c.bad = 0;
    st = stm__arrays_take_record(&c, r, dec->detail);
    if (st == STM_OK && (r->array != a || c.left != 0))
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                       "static array \"%s\": its chunk is invalid", dec->arrays[a].name);
    return st;
}

/* Reads and checks the AVAR chunk of segment s into dec->avar: one record per
 * time-varying array, in directory order. */
static stm_status load_avar(stm_decoder *dec, uint32_t s)
{
    const stm__index_entry *e = &dec->index.segments[s];
    uint64_t offset = e->offset + e->size, size;
    uint32_t tag, crc, count, a = 0, k;
    stm__cursor c;
    stm_status st;
    if (dec->avar_segment == (int64_t)s)
        return STM_OK;
    drop_cursors(dec);
    dec->avar_segment = -1;
    st = stm__read_chunk_header(&dec->source, offset, &tag, &size, &crc, dec->detail);
    if (st == STM_OK && tag != STM__TAG_AVAR)
        st = stm__fail(dec->detail, STM_ERROR_CORRUPT,
                       "segment %u: its arrays' chunk is missing", s);
    if (st == STM_OK)
        st = stm__read_chunk_body(&dec->source, offset, size, crc, &dec->avar, dec->detail);
    if (st != STM_OK)
        return st == STM_ERROR_TRUNCATED ? STM_ERROR_CORRUPT : st;
    c.p = dec->avar.data;
    c.left = dec->avar.size;
    c.bad = 0;
    if (stm__take_u32(&c) != s)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                         "segment %u: its arrays' chunk names another segment", s);
    count = stm__take_u32(&c);
    for (k = 0; k < count && !c.bad; k++) {
        stm__array_record r;
        size_t at = dec->avar.size - c.left;
        while (a < dec->num_arrays && (dec->arrays[a].flags & STM_ARRAY_STATIC))
            a++;
        st = stm__arrays_take_record(&c, &r, dec->detail);
        if (st != STM_OK)
            return st;
        if (a >= dec->num_arrays || r.array != a)
            return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                             "segment %u: its arrays' chunk does not follow the directory", s);
        dec->avar_at[a++] = at;
    }
    while (a < dec->num_arrays && (dec->arrays[a].flags & STM_ARRAY_STATIC))
        a++;
    if (c.bad || k != count || a != dec->num_arrays || c.left != 0)
        return stm__fail(dec->detail, STM_ERROR_CORRUPT,
                         "segment %u: its arrays' chunk does not hold every time-varying "
                         "array",
                         s);
    dec->avar_segment = s;
    return STM_OK;
}

static stm_status avar_record(stm_decoder *dec, uint32_t a, stm__array_record *r)
{
    stm__cursor c;
    c.p = dec->avar.data + dec->avar_at[a];
    c.left = dec->avar.size - dec->avar_at[a];
    c.bad = 0;
    return stm__arrays_take_record(&c, r, dec->detail);
}

/* An open stream and an array of it. */
static stm_status check_array(stm_decoder *dec, uint32_t index)
{
    stm_status st = check_open(dec);
    if (st != STM_OK)
        return st;
    if (index >= dec->num_arrays)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT, "array %u does not exist",
                         index);
    return STM_OK;
}

stm_status stm_decoder_read_array(stm_decoder *dec, uint32_t index, uint64_t first,
                                  uint64_t count, void *values)
{
    const stm__array_decl *d;
    size_t frame_bytes;
    uint64_t k;
    stm_status st;
    if (!values)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_array(dec, index)) != STM_OK)
        return st;
    if (first >= dec->index.num_frames || count > dec->index.num_frames - first)
        return stm__fail(dec->detail, STM_ERROR_INVALID_ARGUMENT,
                         "frames %llu to %llu are not all in the stream's %llu",
                         (unsigned long long)first, (unsigned long long)(first + count),
                         (unsigned long long)dec->index.num_frames);
    d = &dec->arrays[index];
    frame_bytes = (size_t)(d->num_tuples * d->components * stm_dtype_size(d->dtype));
    if (count == 0)
        return STM_OK;
    if (d->flags & STM_ARRAY_STATIC) {
        stm__array_record r;
        stm__array_cursor cur;
        memset(&cur, 0, sizeof(cur));
        st = read_static(dec, index, &r);
        if (st == STM_OK)
            st = start_cursor(dec, &cur, d, 1, &r);
        if (st != STM_OK) {
            stm__array_cursor_free(&cur);
            return st;
        }
        st = stm__array_cursor_next(&cur, values, dec->detail);
        stm__array_cursor_free(&cur);
        for (k = 1; st == STM_OK && k < count; k++)
            memcpy((uint8_t *)values + k * frame_bytes, values, frame_bytes);
        return st;
    }
    for (k = 0; k < count; k++) {
        uint64_t t = first + k;
        uint32_t s = find_segment(dec, t);
        const stm__index_entry *e = &dec->index.segments[s];
        uint32_t local = (uint32_t)(t - e->first_frame);
        stm__array_cursor *cur = &dec->cursors[index];
        st = load_avar(dec, s);
        if (st != STM_OK)
            return st;
        if (dec->cursor_segment[index] != (int64_t)s) {
            stm__array_record r;
            if (dec->cursor_segment[index] >= 0)
                stm__array_cursor_free(cur);
            dec->cursor_segment[index] = -1;
            memset(cur, 0, sizeof(*cur));
            st = avar_record(dec, index, &r);
            if (st == STM_OK)
                st = start_cursor(dec, cur, d, e->num_frames, &r);
            if (st != STM_OK) {
                stm__array_cursor_free(cur);
                return st;
            }
            dec->cursor_segment[index] = s;
        }
        if (cur->next_frame != local)
            st = stm__array_cursor_seek(cur, local, dec->detail);
        if (st == STM_OK)
            st = stm__array_cursor_next(cur, (uint8_t *)values + k * frame_bytes, dec->detail);
        if (st != STM_OK) {
            stm__array_cursor_free(cur);
            dec->cursor_segment[index] = -1;
            return st;
        }
    }
    return STM_OK;
}

stm_status stm_decoder_array_stats(stm_decoder *dec, uint32_t index, stm_array_stats *stats)
{
    const stm__array_decl *d;
    double sse = 0;
    uint64_t tuple_values;
    uint32_t s;
    stm_status st;
    if (!stats)
        return STM_ERROR_INVALID_ARGUMENT;
    if ((st = check_array(dec, index)) != STM_OK)
        return st;
    d = &dec->arrays[index];
    tuple_values = d->num_tuples * d->components;
    memset(stats, 0, sizeof(*stats));
    if (d->flags & STM_ARRAY_STATIC) {
        stm__array_record r;
        if (dec->index.num_segments == 0)
            return STM_OK;
        st = read_static(dec, index, &r);
        if (st != STM_OK)
            return st;
        stm__array_stats_add(stats, &sse, &r, tuple_values);
    } else {
        for (s = 0; s < dec->index.num_segments; s++) {
            stm__array_record r;
            st = load_avar(dec, s);
            if (st == STM_OK)
                st = avar_record(dec, index, &r);
            if (st != STM_OK)
                return st;
            stm__array_stats_add(stats, &sse, &r,
                                 tuple_values * dec->index.segments[s].num_frames);
        }
    }
    stm__array_stats_finish(stats, sse);
    return STM_OK;
}
