/*
 * obj.c - OBJ (Wavefront) meshes: parsing (only `v` and `f` records matter here) and
 * writing one frame.  The face text and the file writer are shared with the OBJ
 * directory writer of obj_sequence.c.
 */
#include "aio_internal.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---------------------------------------------------------------------------------
 * OBJ reading
 * ------------------------------------------------------------------------------ */

void stm_aio_mesh_free(stm_aio_mesh *mesh)
{
    if (!mesh)
        return;
    free(mesh->positions);
    free(mesh->cell_types);
    free(mesh->cell_offsets);
    free(mesh->connectivity);
    memset(mesh, 0, sizeof *mesh);
}

static int is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* Next whitespace-delimited token of a NUL-terminated line; NUL-terminates it in place
 * and advances *cursor.  NULL at the end of the line. */
static char *next_token(char **cursor)
{
    char *p = *cursor, *start;
    while (is_space(*p))
        ++p;
    if (*p == '\0') {
        *cursor = p;
        return NULL;
    }
    start = p;
    while (*p && !is_space(*p))
        ++p;
    if (*p) {
        *p = '\0';
        ++p;
    }
    *cursor = p;
    return start;
}

/* Parse a decimal integer filling the whole of [s, *end-of-part) where the part ends at
 * '/' or NUL.  Returns 1 and sets *value and *rest (pointing at '/' or NUL). */
static int parse_int_part(const char *s, long long *value, const char **rest)
{
    const char *p = s;
    int neg = 0;
    long long v = 0;
    if (*p == '+' || *p == '-') {
        neg = *p == '-';
        ++p;
    }
    if (!isdigit((unsigned char)*p))
        return 0;
    while (isdigit((unsigned char)*p)) {
        if (v > 1000000000000000LL)
            v = 1000000000000000LL; /* saturate: certainly out of range anyway */
        else
            v = v * 10 + (*p - '0');
        ++p;
    }
    if (*p != '\0' && *p != '/')
        return 0;
    *value = neg ? -v : v;
    *rest = p;
    return 1;
}

/* One parse: the arrays of the mesh being built, and where the parse is, for the
 * messages ("NAME:LINE: ..."). */
typedef struct obj_parser {
    float *pos;
    size_t pos_cap;
    size_t num_vertices;
    uint8_t *types;
    size_t types_cap;
    uint32_t *offsets;
    size_t offsets_cap;
    unsigned long *cell_line; /* line of each face, for the final index check */
    size_t cell_line_cap;
    size_t num_cells;
    uint32_t *conn;
    size_t conn_cap;
    size_t conn_size;
    const char *name;
    unsigned long line;
    char *err;
    size_t err_size;
} obj_parser;

static void obj_parser_free(obj_parser *ps)
{
    free(ps->pos);
    free(ps->types);
    free(ps->offsets);
    free(ps->cell_line);
    free(ps->conn);
}

/* A `v` record (after its keyword): x y z, then any further numbers (w, vertex
 * colours), which must be numbers but are ignored. */
static stm_aio_status parse_vertex_line(obj_parser *ps, char *cursor)
{
    char *tok;
    int count = 0;
    double xyz[3] = {0, 0, 0};
    while ((tok = next_token(&cursor)) != NULL) {
        char *num_end;
        double d = strtod(tok, &num_end);
        if (num_end == tok || *num_end != '\0')
            return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                                 "%s:%lu: malformed number '%s' in a vertex", ps->name,
                                 ps->line, tok);
        if (count < 3) {
            if (!isfinite(d) || !isfinite((float)d))
                return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                                     "%s:%lu: vertex %lu has a non-finite %s coordinate "
                                     "(%s)",
                                     ps->name, ps->line, (unsigned long)ps->num_vertices,
                                     stm_aio__axis_name((size_t)count), tok);
            xyz[count] = d;
        }
        ++count;
    }
    if (count < 3)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                             "%s:%lu: vertex with %d coordinate%s (need 3)", ps->name,
                             ps->line, count, count == 1 ? "" : "s");
    if (ps->num_vertices >= UINT32_MAX)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                             "%s:%lu: more than %lu vertices", ps->name, ps->line,
                             (unsigned long)UINT32_MAX);
    if (!stm_aio__reserve((void **)&ps->pos, &ps->pos_cap, 3 * (ps->num_vertices + 1),
                          sizeof *ps->pos))
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, ps->err, ps->err_size,
                             "%s: out of memory", ps->name);
    ps->pos[3 * ps->num_vertices + 0] = (float)xyz[0];
    ps->pos[3 * ps->num_vertices + 1] = (float)xyz[1];
    ps->pos[3 * ps->num_vertices + 2] = (float)xyz[2];
    ++ps->num_vertices;
    return STM_AIO_OK;
}

/* One corner of an `f` record: `i`, `i/t`, `i//n` or `i/t/n`, where the vertex index i
 * counts from 1, or back from the last vertex read when negative.  *vertex receives
 * the 0-based index; a positive one is checked against the vertex count only once
 * the whole file is read (faces may come before their vertices). */
static stm_aio_status parse_face_corner(const obj_parser *ps, const char *tok,
                                        long long *vertex)
{
    long long idx, other;
    const char *rest;
    int parts = 1;
    if (!parse_int_part(tok, &idx, &rest))
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                             "%s:%lu: malformed face index '%s'", ps->name, ps->line,
                             tok);
    while (*rest == '/') {
        ++rest;
        ++parts;
        if (parts > 3 ||
            (*rest != '/' && *rest != '\0' && !parse_int_part(rest, &other, &rest)))
            return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                                 "%s:%lu: malformed face index '%s'", ps->name, ps->line,
                                 tok);
    }
    if (idx == 0)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                             "%s:%lu: face index 0 is invalid (OBJ indices start at 1)",
                             ps->name, ps->line);
    if (idx < 0) {
        *vertex = (long long)ps->num_vertices + idx;
        if (*vertex < 0)
            return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                                 "%s:%lu: relative face index %lld out of range (only "
                                 "%lu vertices so far)",
                                 ps->name, ps->line, idx,
                                 (unsigned long)ps->num_vertices);
    } else {
        *vertex = idx - 1;
        if (*vertex >= (long long)UINT32_MAX)
            return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                                 "%s:%lu: face index %lld out of range", ps->name,
                                 ps->line, idx);
    }
    return STM_AIO_OK;
}

/* Close the face whose `points` corners were just appended to conn: a triangle, quad
 * or polygon cell of this line. */
static stm_aio_status add_face(obj_parser *ps, size_t points)
{
    if (points < 3)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                             "%s:%lu: face with %lu point%s (need at least 3)", ps->name,
                             ps->line, (unsigned long)points, points == 1 ? "" : "s");
    if (!stm_aio__reserve((void **)&ps->types, &ps->types_cap, ps->num_cells + 1,
                          sizeof *ps->types) ||
        !stm_aio__reserve((void **)&ps->offsets, &ps->offsets_cap, ps->num_cells + 2,
                          sizeof *ps->offsets) ||
        !stm_aio__reserve((void **)&ps->cell_line, &ps->cell_line_cap, ps->num_cells + 1,
                          sizeof *ps->cell_line))
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, ps->err, ps->err_size,
                             "%s: out of memory", ps->name);
    ps->types[ps->num_cells] = (uint8_t)(points == 3 ? 5 : points == 4 ? 9 : 7);
    ps->cell_line[ps->num_cells] = ps->line;
    ps->offsets[ps->num_cells + 1] = (uint32_t)ps->conn_size;
    ++ps->num_cells;
    return STM_AIO_OK;
}

/* An `f` record (after its keyword): its corners, then the face. */
static stm_aio_status parse_face_line(obj_parser *ps, char *cursor)
{
    char *tok;
    size_t points = 0;
    while ((tok = next_token(&cursor)) != NULL) {
        long long vertex = 0;
        stm_aio_status st = parse_face_corner(ps, tok, &vertex);
        if (st != STM_AIO_OK)
            return st;
        if (ps->conn_size >= UINT32_MAX)
            return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                                 "%s:%lu: more than %lu face corners in total", ps->name,
                                 ps->line, (unsigned long)UINT32_MAX);
        if (!stm_aio__reserve((void **)&ps->conn, &ps->conn_cap, ps->conn_size + 1,
                              sizeof *ps->conn))
            return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, ps->err, ps->err_size,
                                 "%s: out of memory", ps->name);
        ps->conn[ps->conn_size++] = (uint32_t)vertex;
        ++points;
    }
    return add_face(ps, points);
}

/* A keyword no OBJ writer makes, and so most likely a damaged `v` or `f` record:
 * one with a byte outside printable ASCII (a UTF-8 byte order mark in the middle of a
 * file, a no-break or zero-width space, a control character), or 'v' or 'f' glued to
 * a number.  Ignoring such a line, as other unknown records are, would silently drop
 * a vertex (and shift every face index after it) or a face.  A line that holds
 * nothing visible (only such bytes, and no other token: the DOS end-of-file mark
 * 0x1A, a stray byte order mark before a comment) loses nothing and is ignored. */
static int is_damaged_keyword(const char *kw, const char *rest)
{
    const unsigned char *p = (const unsigned char *)kw;
    int invisible = 0, visible = 0;
    if ((kw[0] == 'v' || kw[0] == 'f') &&
        (isdigit((unsigned char)kw[1]) || kw[1] == '-' || kw[1] == '+' || kw[1] == '.'))
        return 1;
    for (; *p; ++p) {
        if (*p < 0x21 || *p > 0x7e)
            invisible = 1;
        else
            visible = 1;
    }
    if (!invisible)
        return 0;
    while (is_space(*rest))
        ++rest;
    return visible || *rest != '\0';
}

/* The error of a damaged keyword (is_damaged_keyword), showing its first bytes with
 * every byte outside printable ASCII as \xHH. */
static stm_aio_status damaged_keyword_error(const obj_parser *ps, const char *kw)
{
    char shown[4 * 24 + 4];
    size_t n = 0, i;
    int invisible = 0;
    for (i = 0; kw[i] && i < 24; ++i) {
        unsigned char c = (unsigned char)kw[i];
        if (c < 0x21 || c > 0x7e) {
            snprintf(shown + n, sizeof shown - n, "\\x%02X", c);
            n += 4;
            invisible = 1;
        } else {
            shown[n++] = (char)c;
        }
    }
    if (kw[i])
        shown[n++] = '.', shown[n++] = '.', shown[n++] = '.';
    shown[n] = '\0';
    if (invisible)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                             "%s:%lu: unexpected bytes in the record '%s' (a byte order "
                             "mark or other invisible characters before the keyword?)",
                             ps->name, ps->line, shown);
    return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                         "%s:%lu: malformed record '%s' (no space after '%c'?)", ps->name,
                         ps->line, shown, kw[0]);
}

/* One line, NUL-terminated at `eol`: the comment cut off, then the record handed to
 * its parser by keyword. */
static stm_aio_status parse_line(obj_parser *ps, char *line, const char *eol)
{
    char *cursor = line, *kw, *hash;
    /* Embedded NULs would silently cut the line: treat them as malformed. */
    if (strlen(cursor) != (size_t)(eol - cursor))
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                             "%s:%lu: unexpected NUL byte (not a text OBJ file?)",
                             ps->name, ps->line);
    hash = strchr(cursor, '#');
    if (hash)
        *hash = '\0';
    kw = next_token(&cursor);
    if (!kw)
        return STM_AIO_OK;
    if (strcmp(kw, "v") == 0)
        return parse_vertex_line(ps, cursor);
    if (strcmp(kw, "f") == 0)
        return parse_face_line(ps, cursor);
    if (is_damaged_keyword(kw, cursor))
        return damaged_keyword_error(ps, kw);
    /* Every other record (vn, vt, vp, g, o, s, l, usemtl, mtllib, ...) is ignored. */
    return STM_AIO_OK;
}

/* After the last line: a vertex at least, and every face index below the vertex
 * count. */
static stm_aio_status check_faces(const obj_parser *ps)
{
    size_t c;
    if (ps->num_vertices == 0)
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                             "%s: no vertices (no 'v' line)", ps->name);
    for (c = 0; c < ps->num_cells; ++c) {
        uint32_t k;
        for (k = ps->offsets[c]; k < ps->offsets[c + 1]; ++k)
            if (ps->conn[k] >= ps->num_vertices)
                return stm_aio__fail(STM_AIO_ERROR_FORMAT, ps->err, ps->err_size,
                                     "%s:%lu: face index %lu out of range (the file has "
                                     "%lu vertices)",
                                     ps->name, ps->cell_line[c],
                                     (unsigned long)ps->conn[k] + 1,
                                     (unsigned long)ps->num_vertices);
    }
    return STM_AIO_OK;
}

/* Hand the arrays over to *mesh; the parser keeps none of them (on failure *mesh is
 * zeroed again). */
static stm_aio_status finish_mesh(obj_parser *ps, stm_aio_mesh *mesh)
{
    mesh->num_vertices = (uint32_t)ps->num_vertices;
    mesh->positions = ps->pos;
    ps->pos = NULL;
    mesh->num_cells = ps->num_cells;
    /* Keep non-NULL arrays even for 0 cells, so that callers can pass them on. */
    if (!ps->types)
        ps->types = (uint8_t *)malloc(1);
    if (!ps->conn)
        ps->conn = (uint32_t *)malloc(sizeof(uint32_t));
    if (!ps->types || !ps->conn) {
        stm_aio_mesh_free(mesh);
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, ps->err, ps->err_size,
                             "%s: out of memory", ps->name);
    }
    mesh->cell_types = ps->types;
    ps->types = NULL;
    mesh->cell_offsets = ps->offsets;
    ps->offsets = NULL;
    mesh->connectivity = ps->conn;
    ps->conn = NULL;
    return STM_AIO_OK;
}

/* Files that are certainly not OBJ text, told by their first bytes, so that the
 * message says what was given instead of a NUL byte on line 1. */
static const char *binary_format_name(const char *buf, size_t size)
{
    static const unsigned char stm_magic[8] = {0x89, 'S', 'T', 'M', '\r', '\n', 0x1A, '\n'};
    if (size >= sizeof stm_aio__pc2_signature &&
        memcmp(buf, stm_aio__pc2_signature, sizeof stm_aio__pc2_signature) == 0)
        return "a PC2 point cache";
    if (size >= sizeof stm_magic && memcmp(buf, stm_magic, sizeof stm_magic) == 0)
        return "a .stm file";
    return NULL;
}

/* Parse NUL-terminated text `buf` of `size` bytes, modifying it in place. */
static stm_aio_status parse_obj_in_place(char *buf, size_t size, const char *name,
                                         stm_aio_mesh *mesh, char *err, size_t err_size)
{
    obj_parser ps;
    char *p = buf, *end = buf + size;
    stm_aio_status st = STM_AIO_OK;

    memset(&ps, 0, sizeof ps);
    memset(mesh, 0, sizeof *mesh);
    ps.name = name ? name : "<obj>";
    ps.err = err;
    ps.err_size = err_size;
    if (binary_format_name(buf, size))
        return stm_aio__fail(STM_AIO_ERROR_FORMAT, err, err_size, "%s is %s, not an OBJ file",
                             ps.name, binary_format_name(buf, size));
    /* A UTF-8 byte order mark (EF BB BF), which some editors put at the start of a
     * text file, is not part of the first line. */
    if (size >= 3 && (unsigned char)buf[0] == 0xEF && (unsigned char)buf[1] == 0xBB &&
        (unsigned char)buf[2] == 0xBF)
        p += 3;

    if (!stm_aio__reserve((void **)&ps.offsets, &ps.offsets_cap, 1, sizeof *ps.offsets))
        st = stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                           "%s: out of memory", ps.name);
    else
        ps.offsets[0] = 0;
    while (st == STM_AIO_OK && p < end) {
        char *eol = p;
        while (eol < end && *eol != '\n')
            ++eol;
        *eol = '\0';
        ++ps.line;
        st = parse_line(&ps, p, eol);
        p = eol + 1;
    }
    if (st == STM_AIO_OK)
        st = check_faces(&ps);
    if (st == STM_AIO_OK)
        st = finish_mesh(&ps, mesh);
    if (st == STM_AIO_OK)
        stm_aio__clear_err(err, err_size);
    obj_parser_free(&ps);
    return st;
}

stm_aio_status stm_aio_parse_obj(const char *text, size_t size, const char *name,
                                 stm_aio_mesh *mesh, char *err, size_t err_size)
{
    char *copy;
    stm_aio_status st;
    if (!mesh)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "mesh is NULL");
    memset(mesh, 0, sizeof *mesh);
    if (!text && size > 0)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "text is NULL");
    copy = (char *)malloc(size + 1);
    if (!copy)
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    if (size)
        memcpy(copy, text, size);
    copy[size] = '\0';
    st = parse_obj_in_place(copy, size, name, mesh, err, err_size);
    free(copy);
    return st;
}

stm_aio_status stm_aio_read_obj(const char *path, stm_aio_mesh *mesh, char *err,
                                size_t err_size)
{
    return stm_aio__read_obj_limited(path, STM_AIO_OBJ_MAX_BYTES, mesh, err, err_size);
}

stm_aio_status stm_aio__read_obj_limited(const char *path, uint64_t max_bytes,
                                         stm_aio_mesh *mesh, char *err, size_t err_size)
{
    char *buf;
    size_t size;
    stm_aio_status st;
    if (!mesh)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "mesh is NULL");
    memset(mesh, 0, sizeof *mesh);
    if (!path)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "path is NULL");
    st = stm_aio__read_whole_file(path, max_bytes, &buf, &size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    st = parse_obj_in_place(buf, size, path, mesh, err, err_size);
    free(buf);
    return st;
}

/* ---------------------------------------------------------------------------------
 * OBJ writing
 * ------------------------------------------------------------------------------ */

static int is_3d_cell(unsigned t)
{
    return t == 10 || t == 12 || t == 13 || t == 14;
}

/* Format the face/line/point records of the cells once, as OBJ text. */
stm_aio_status stm_aio__cells_to_obj_text(uint32_t num_vertices, size_t num_cells,
                                          const uint8_t *types, const uint32_t *offsets,
                                          const uint32_t *conn, char **out,
                                          size_t *out_len, char *err, size_t err_size)
{
    char *text = NULL;
    size_t cap = 0, len = 0, c;
    stm_aio_status st = STM_AIO_OK;
    *out = NULL;
    *out_len = 0;
    if (num_cells > 0 && (!offsets || !conn))
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "cell arrays are NULL");
    if (num_cells > 0 && offsets[0] != 0)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "cell_offsets[0] is %lu, not 0", (unsigned long)offsets[0]);
    for (c = 0; c < num_cells; ++c) {
        unsigned t = types ? types[c] : 7u;
        char kw;
        uint32_t k, n;
        if (offsets[c + 1] < offsets[c]) {
            st = stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                               "cell offsets decrease at cell %lu", (unsigned long)c);
            goto bad;
        }
        n = offsets[c + 1] - offsets[c];
        if (t == 5 || t == 7 || t == 9) {
            kw = 'f';
            if (n < 3) { /* the reader refuses such a face */
                st = stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                                   "cell %lu is a face of %lu point%s; an OBJ face needs "
                                   "at least 3", (unsigned long)c, (unsigned long)n,
                                   n == 1 ? "" : "s");
                goto bad;
            }
        } else if (t == 3 || t == 4) {
            kw = 'l';
        } else if (t == 1) {
            kw = 'p';
        } else if (is_3d_cell(t)) {
            st = stm_aio__fail(STM_AIO_ERROR_UNSUPPORTED, err, err_size,
                               "OBJ cannot hold 3D cells (cell %lu has VTK type %u); "
                               "write a .pc2 instead", (unsigned long)c, t);
            goto bad;
        } else {
            st = stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                               "cell %lu has unknown type %u", (unsigned long)c, t);
            goto bad;
        }
        /* keyword + n * (space + up to 10 digits) + newline */
        if (!stm_aio__reserve((void **)&text, &cap, len + 2 + (size_t)n * 11 + 1, 1)) {
            st = stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                               "out of memory formatting the faces");
            goto bad;
        }
        text[len++] = kw;
        for (k = offsets[c]; k < offsets[c + 1]; ++k) {
            char digits[12];
            int nd = 0;
            uint64_t v;
            if (conn[k] >= num_vertices) {
                st = stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                                   "cell %lu uses vertex %lu, but there are %lu vertices",
                                   (unsigned long)c, (unsigned long)conn[k],
                                   (unsigned long)num_vertices);
                goto bad;
            }
            v = (uint64_t)conn[k] + 1;
            do {
                digits[nd++] = (char)('0' + (int)(v % 10));
                v /= 10;
            } while (v);
            text[len++] = ' ';
            while (nd)
                text[len++] = digits[--nd];
        }
        text[len++] = '\n';
    }
    *out = text;
    *out_len = len;
    return STM_AIO_OK;
bad:
    free(text);
    return st;
}

static stm_aio_status obj_too_large(const char *name, uint32_t num_vertices,
                                    uint64_t max_bytes, char *err, size_t err_size)
{
    return stm_aio__fail(STM_AIO_ERROR_UNSUPPORTED, err, err_size,
                         "%s: the OBJ text of this frame (%lu vertices) would exceed %llu "
                         "bytes, the most an OBJ reader here takes; write a .pc2 instead",
                         name, (unsigned long)num_vertices, (unsigned long long)max_bytes);
}

stm_aio_status stm_aio__write_obj_text(FILE *fp, const char *name, uint32_t num_vertices,
                                       const float *xyz, const char *faces,
                                       size_t faces_len, uint64_t max_bytes, char *err,
                                       size_t err_size)
{
    uint64_t total = faces_len;
    uint32_t v;
    if (total > max_bytes)
        return obj_too_large(name, num_vertices, max_bytes, err, err_size);
    for (v = 0; v < num_vertices; ++v) {
        int n = fprintf(fp, "v %.9g %.9g %.9g\n", (double)xyz[3 * (size_t)v],
                        (double)xyz[3 * (size_t)v + 1], (double)xyz[3 * (size_t)v + 2]);
        if (n <= 0)
            return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s",
                                 name, strerror(errno));
        total += (uint64_t)n;
        if (total > max_bytes)
            return obj_too_large(name, num_vertices, max_bytes, err, err_size);
    }
    if (faces_len && fwrite(faces, 1, faces_len, fp) != faces_len)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s", name,
                             strerror(errno));
    return STM_AIO_OK;
}

stm_aio_status stm_aio_write_obj(const char *path, uint32_t num_vertices,
                                 const float *xyz, size_t num_cells,
                                 const uint8_t *cell_types, const uint32_t *cell_offsets,
                                 const uint32_t *connectivity, char *err, size_t err_size)
{
    return stm_aio__write_obj_limited(path, STM_AIO_OBJ_MAX_BYTES, num_vertices, xyz,
                                      num_cells, cell_types, cell_offsets, connectivity,
                                      err, err_size);
}

stm_aio_status stm_aio__write_obj_limited(const char *path, uint64_t max_bytes,
                                          uint32_t num_vertices, const float *xyz,
                                          size_t num_cells, const uint8_t *cell_types,
                                          const uint32_t *cell_offsets,
                                          const uint32_t *connectivity, char *err,
                                          size_t err_size)
{
    char *faces, *partial = NULL;
    size_t faces_len;
    FILE *fp = NULL;
    stm_aio_status st;
    if (!path || !xyz || num_vertices == 0)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "stm_aio_write_obj: NULL path or frame, or no vertex");
    st = stm_aio__check_finite_frame(xyz, num_vertices, 0, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    st = stm_aio__cells_to_obj_text(num_vertices, num_cells, cell_types, cell_offsets,
                                    connectivity, &faces, &faces_len, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    st = stm_aio__create_temporary(path, &partial, &fp, err, err_size);
    if (st == STM_AIO_OK) {
        st = stm_aio__write_obj_text(fp, path, num_vertices, xyz, faces, faces_len,
                                     max_bytes, err, err_size);
        if (st == STM_AIO_OK) {
            st = stm_aio__commit_temporary(fp, partial, path, err, err_size);
        } else {
            fclose(fp);
            unlink(partial);
        }
        free(partial);
    }
    free(faces);
    if (st == STM_AIO_OK)
        stm_aio__clear_err(err, err_size);
    return st;
}
