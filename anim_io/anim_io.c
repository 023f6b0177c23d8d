/*
 * anim_io.c - OBJ, PC2, MDD and OBJ-sequence input/output for the stm tool and pystm.
 *
 * Formats:
 *  - OBJ (Wavefront): only `v` and `f` records matter here.
 *  - POINTCACHE2 (.pc2, Blender / 3ds Max): 32-byte little-endian header, then
 *    float32 x,y,z per point per sample.
 *  - MDD (LightWave / Blender): big-endian int32 frames, int32 points, float32 times,
 *    then float32 x,y,z per point per frame.
 * See anim_io.h for the contract of every function.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#ifndef _FILE_OFFSET_BITS
#define _FILE_OFFSET_BITS 64
#endif

#include "anim_io.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <glob.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

/* ---------------------------------------------------------------------------------
 * Messages
 * ------------------------------------------------------------------------------ */

#if defined(__GNUC__)
#define AIO_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define AIO_PRINTF(a, b)
#endif

static stm_aio_status fail(stm_aio_status status, char *err, size_t err_size,
                           const char *fmt, ...) AIO_PRINTF(4, 5);

static stm_aio_status fail(stm_aio_status status, char *err, size_t err_size,
                           const char *fmt, ...)
{
    if (err && err_size > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, err_size, fmt, ap);
        va_end(ap);
    }
    return status;
}

static void clear_err(char *err, size_t err_size)
{
    if (err && err_size > 0)
        err[0] = '\0';
}

const char *stm_aio_status_string(stm_aio_status status)
{
    switch (status) {
    case STM_AIO_OK: return "success";
    case STM_AIO_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case STM_AIO_ERROR_OUT_OF_MEMORY: return "out of memory";
    case STM_AIO_ERROR_IO: return "input/output error";
    case STM_AIO_ERROR_FORMAT: return "malformed file";
    case STM_AIO_ERROR_MISMATCH: return "frames disagree";
    case STM_AIO_ERROR_UNSUPPORTED: return "not representable in this format";
    }
    return "unknown status";
}

/* ---------------------------------------------------------------------------------
 * Small helpers
 * ------------------------------------------------------------------------------ */

static char *dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = (char *)malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

static char *concat(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    char *d = (char *)malloc(na + nb + 1);
    if (d) {
        memcpy(d, a, na);
        memcpy(d + na, b, nb + 1);
    }
    return d;
}

/* Make room for `need` elements of `elem` bytes in *p (capacity *cap elements). */
static int reserve(void **p, size_t *cap, size_t need, size_t elem)
{
    size_t ncap;
    void *np;
    if (need <= *cap)
        return 1;
    ncap = *cap ? *cap : 64;
    while (ncap < need) {
        if (ncap > ((size_t)-1) / 2)
            return 0;
        ncap *= 2;
    }
    if (ncap > ((size_t)-1) / elem)
        return 0;
    np = realloc(*p, ncap * elem);
    if (!np)
        return 0;
    *p = np;
    *cap = ncap;
    return 1;
}

int stm_aio_ends_with_ci(const char *s, const char *suffix)
{
    size_t ns = strlen(s), nx = strlen(suffix), i;
    if (nx > ns)
        return 0;
    for (i = 0; i < nx; ++i)
        if (tolower((unsigned char)s[ns - nx + i]) != tolower((unsigned char)suffix[i]))
            return 0;
    return 1;
}

static uint32_t load_le32(const unsigned char *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static uint32_t load_be32(const unsigned char *p)
{
    return (uint32_t)p[3] | ((uint32_t)p[2] << 8) | ((uint32_t)p[1] << 16) |
           ((uint32_t)p[0] << 24);
}

static void store_le32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v & 0xff);
    p[1] = (unsigned char)((v >> 8) & 0xff);
    p[2] = (unsigned char)((v >> 16) & 0xff);
    p[3] = (unsigned char)((v >> 24) & 0xff);
}

static float bits_to_float(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static void store_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24);
    p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8);
    p[3] = (unsigned char)v;
}

static uint32_t float_to_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

static int32_t as_int32(uint32_t u)
{
    /* Two's complement reinterpretation without implementation-defined casts. */
    if (u <= 0x7fffffffu)
        return (int32_t)u;
    return (int32_t)(u - 0x80000000u) - 0x7fffffff - 1;
}

static const char *axis_name(size_t axis)
{
    return axis == 0 ? "x" : axis == 1 ? "y" : "z";
}

/* Compare file names in natural order: runs of digits compare as numbers. */
static int natural_compare(const char *a, const char *b)
{
    const unsigned char *p = (const unsigned char *)a, *q = (const unsigned char *)b;
    while (*p && *q) {
        if (isdigit(*p) && isdigit(*q)) {
            const unsigned char *pe, *qe;
            size_t lp, lq;
            while (*p == '0' && isdigit(p[1]))
                ++p;
            while (*q == '0' && isdigit(q[1]))
                ++q;
            for (pe = p; isdigit(*pe); ++pe) {
            }
            for (qe = q; isdigit(*qe); ++qe) {
            }
            lp = (size_t)(pe - p);
            lq = (size_t)(qe - q);
            if (lp != lq)
                return lp < lq ? -1 : 1;
            for (; p < pe; ++p, ++q)
                if (*p != *q)
                    return *p < *q ? -1 : 1;
            continue;
        }
        if (*p != *q)
            return *p < *q ? -1 : 1;
        ++p;
        ++q;
    }
    if (*p || *q)
        return *p ? 1 : -1;
    return strcmp(a, b); /* "frame01" vs "frame1": decide by bytes, deterministically */
}

static int natural_compare_qsort(const void *a, const void *b)
{
    return natural_compare(*(const char *const *)a, *(const char *const *)b);
}

/* Read a whole file into a malloc()ed, NUL-terminated buffer. */
static stm_aio_status read_whole_file(const char *path, char **out, size_t *out_size,
                                      char *err, size_t err_size)
{
    FILE *fp;
    char *buf = NULL;
    size_t cap = 0, size = 0;
    *out = NULL;
    *out_size = 0;
    fp = fopen(path, "rb");
    if (!fp)
        return fail(STM_AIO_ERROR_IO, err, err_size, "cannot open %s: %s", path,
                    strerror(errno));
    for (;;) {
        size_t got;
        if (!reserve((void **)&buf, &cap, size + 65536 + 1, 1)) {
            free(buf);
            fclose(fp);
            return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                        "%s: out of memory reading the file", path);
        }
        got = fread(buf + size, 1, cap - size - 1, fp);
        size += got;
        if (got == 0) {
            if (ferror(fp)) {
                int e = errno;
                free(buf);
                fclose(fp);
                return fail(STM_AIO_ERROR_IO, err, err_size, "cannot read %s: %s", path,
                            strerror(e));
            }
            break;
        }
    }
    fclose(fp);
    buf[size] = '\0';
    *out = buf;
    *out_size = size;
    return STM_AIO_OK;
}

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

typedef struct obj_builder {
    float *pos;
    size_t pos_cap;
    size_t num_vertices;
    uint8_t *types;
    size_t types_cap;
    uint32_t *offsets;
    size_t offsets_cap;
    unsigned long *cell_line;
    size_t cell_line_cap;
    size_t num_cells;
    uint32_t *conn;
    size_t conn_cap;
    size_t conn_size;
} obj_builder;

static void obj_builder_free(obj_builder *b)
{
    free(b->pos);
    free(b->types);
    free(b->offsets);
    free(b->cell_line);
    free(b->conn);
}

/* Parse NUL-terminated text `buf` of `size` bytes, modifying it in place. */
static stm_aio_status parse_obj_in_place(char *buf, size_t size, const char *name,
                                         stm_aio_mesh *mesh, char *err, size_t err_size)
{
    obj_builder b;
    char *p = buf, *end = buf + size;
    unsigned long line = 0;
    stm_aio_status st = STM_AIO_OK;
    size_t c;

    memset(&b, 0, sizeof b);
    memset(mesh, 0, sizeof *mesh);
    if (!name)
        name = "<obj>";

    if (!reserve((void **)&b.offsets, &b.offsets_cap, 1, sizeof *b.offsets)) {
        st = fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "%s: out of memory", name);
        goto done;
    }
    b.offsets[0] = 0;

    while (p < end) {
        char *eol = p, *cursor, *kw, *hash;
        while (eol < end && *eol != '\n')
            ++eol;
        *eol = '\0';
        ++line;
        cursor = p;
        p = eol + 1;
        /* Embedded NULs would silently cut the line: treat them as malformed. */
        if (strlen(cursor) != (size_t)(eol - cursor)) {
            st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                      "%s:%lu: unexpected NUL byte (not a text OBJ file?)", name, line);
            goto done;
        }
        hash = strchr(cursor, '#');
        if (hash)
            *hash = '\0';
        kw = next_token(&cursor);
        if (!kw)
            continue;
        if (strcmp(kw, "v") == 0) {
            char *tok;
            int count = 0;
            double xyz[3] = {0, 0, 0};
            while ((tok = next_token(&cursor)) != NULL) {
                char *num_end;
                double d = strtod(tok, &num_end);
                if (num_end == tok || *num_end != '\0') {
                    st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                              "%s:%lu: malformed number '%s' in a vertex", name, line, tok);
                    goto done;
                }
                if (count < 3) {
                    if (!isfinite(d) || !isfinite((float)d)) {
                        st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                                  "%s:%lu: vertex %lu has a non-finite %s coordinate "
                                  "(%s)",
                                  name, line, (unsigned long)b.num_vertices,
                                  axis_name((size_t)count), tok);
                        goto done;
                    }
                    xyz[count] = d;
                }
                ++count;
            }
            if (count < 3) {
                st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                          "%s:%lu: vertex with %d coordinate%s (need 3)", name, line,
                          count, count == 1 ? "" : "s");
                goto done;
            }
            if (b.num_vertices >= UINT32_MAX) {
                st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                          "%s:%lu: more than %lu vertices", name, line,
                          (unsigned long)UINT32_MAX);
                goto done;
            }
            if (!reserve((void **)&b.pos, &b.pos_cap, 3 * (b.num_vertices + 1),
                         sizeof *b.pos)) {
                st = fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                          "%s: out of memory", name);
                goto done;
            }
            b.pos[3 * b.num_vertices + 0] = (float)xyz[0];
            b.pos[3 * b.num_vertices + 1] = (float)xyz[1];
            b.pos[3 * b.num_vertices + 2] = (float)xyz[2];
            ++b.num_vertices;
        } else if (strcmp(kw, "f") == 0) {
            char *tok;
            size_t points = 0;
            while ((tok = next_token(&cursor)) != NULL) {
                long long idx, other;
                const char *rest;
                int parts = 1;
                long long resolved;
                if (!parse_int_part(tok, &idx, &rest)) {
                    st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                              "%s:%lu: malformed face index '%s'", name, line, tok);
                    goto done;
                }
                while (*rest == '/') {
                    ++rest;
                    ++parts;
                    if (parts > 3 ||
                        (*rest != '/' && *rest != '\0' &&
                         !parse_int_part(rest, &other, &rest))) {
                        st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                                  "%s:%lu: malformed face index '%s'", name, line, tok);
                        goto done;
                    }
                }
                if (idx == 0) {
                    st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                              "%s:%lu: face index 0 is invalid (OBJ indices start at 1)",
                              name, line);
                    goto done;
                }
                if (idx < 0) {
                    resolved = (long long)b.num_vertices + idx;
                    if (resolved < 0) {
                        st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                                  "%s:%lu: relative face index %lld out of range (only "
                                  "%lu vertices so far)",
                                  name, line, idx, (unsigned long)b.num_vertices);
                        goto done;
                    }
                } else {
                    resolved = idx - 1;
                    if (resolved >= (long long)UINT32_MAX) {
                        st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                                  "%s:%lu: face index %lld out of range", name, line,
                                  idx);
                        goto done;
                    }
                }
                if (b.conn_size >= UINT32_MAX) {
                    st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                              "%s:%lu: more than %lu face corners in total", name, line,
                              (unsigned long)UINT32_MAX);
                    goto done;
                }
                if (!reserve((void **)&b.conn, &b.conn_cap, b.conn_size + 1,
                             sizeof *b.conn)) {
                    st = fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                              "%s: out of memory", name);
                    goto done;
                }
                b.conn[b.conn_size++] = (uint32_t)resolved;
                ++points;
            }
            if (points < 3) {
                st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                          "%s:%lu: face with %lu point%s (need at least 3)", name, line,
                          (unsigned long)points, points == 1 ? "" : "s");
                goto done;
            }
            if (!reserve((void **)&b.types, &b.types_cap, b.num_cells + 1,
                         sizeof *b.types) ||
                !reserve((void **)&b.offsets, &b.offsets_cap, b.num_cells + 2,
                         sizeof *b.offsets) ||
                !reserve((void **)&b.cell_line, &b.cell_line_cap, b.num_cells + 1,
                         sizeof *b.cell_line)) {
                st = fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "%s: out of memory",
                          name);
                goto done;
            }
            b.types[b.num_cells] = (uint8_t)(points == 3 ? 5 : points == 4 ? 9 : 7);
            b.cell_line[b.num_cells] = line;
            b.offsets[b.num_cells + 1] = (uint32_t)b.conn_size;
            ++b.num_cells;
        }
        /* Every other record (vn, vt, vp, g, o, s, l, usemtl, mtllib, ...) is ignored. */
    }

    if (b.num_vertices == 0) {
        st = fail(STM_AIO_ERROR_FORMAT, err, err_size, "%s: no vertices (no 'v' line)",
                  name);
        goto done;
    }
    for (c = 0; c < b.num_cells; ++c) {
        uint32_t k;
        for (k = b.offsets[c]; k < b.offsets[c + 1]; ++k) {
            if (b.conn[k] >= b.num_vertices) {
                st = fail(STM_AIO_ERROR_FORMAT, err, err_size,
                          "%s:%lu: face index %lu out of range (the file has %lu "
                          "vertices)",
                          name, b.cell_line[c], (unsigned long)b.conn[k] + 1,
                          (unsigned long)b.num_vertices);
                goto done;
            }
        }
    }

    mesh->num_vertices = (uint32_t)b.num_vertices;
    mesh->positions = b.pos;
    b.pos = NULL;
    mesh->num_cells = b.num_cells;
    /* Keep non-NULL arrays even for 0 cells, so that callers can pass them on. */
    if (!b.types)
        b.types = (uint8_t *)malloc(1);
    if (!b.conn)
        b.conn = (uint32_t *)malloc(sizeof(uint32_t));
    if (!b.types || !b.conn) {
        stm_aio_mesh_free(mesh);
        st = fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "%s: out of memory", name);
        goto done;
    }
    mesh->cell_types = b.types;
    b.types = NULL;
    mesh->cell_offsets = b.offsets;
    b.offsets = NULL;
    mesh->connectivity = b.conn;
    b.conn = NULL;
    clear_err(err, err_size);

done:
    obj_builder_free(&b);
    return st;
}

stm_aio_status stm_aio_parse_obj(const char *text, size_t size, const char *name,
                                 stm_aio_mesh *mesh, char *err, size_t err_size)
{
    char *copy;
    stm_aio_status st;
    if (!mesh)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "mesh is NULL");
    memset(mesh, 0, sizeof *mesh);
    if (!text && size > 0)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "text is NULL");
    copy = (char *)malloc(size + 1);
    if (!copy)
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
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
    char *buf;
    size_t size;
    stm_aio_status st;
    if (!mesh)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "mesh is NULL");
    memset(mesh, 0, sizeof *mesh);
    if (!path)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "path is NULL");
    st = read_whole_file(path, &buf, &size, err, err_size);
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
static stm_aio_status cells_to_obj_text(uint32_t num_vertices, size_t num_cells,
                                        const uint8_t *types, const uint32_t *offsets,
                                        const uint32_t *conn, char **out, size_t *out_len,
                                        char *err, size_t err_size)
{
    char *text = NULL;
    size_t cap = 0, len = 0, c;
    stm_aio_status st = STM_AIO_OK;
    *out = NULL;
    *out_len = 0;
    if (num_cells > 0 && (!offsets || !conn))
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "cell arrays are NULL");
    if (num_cells > 0 && offsets[0] != 0)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "cell_offsets[0] is %lu, not 0", (unsigned long)offsets[0]);
    for (c = 0; c < num_cells; ++c) {
        unsigned t = types ? types[c] : 7u;
        char kw;
        uint32_t k, n;
        if (offsets[c + 1] < offsets[c]) {
            st = fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                      "cell offsets decrease at cell %lu", (unsigned long)c);
            goto bad;
        }
        n = offsets[c + 1] - offsets[c];
        if (t == 5 || t == 7 || t == 9) {
            kw = 'f';
        } else if (t == 3 || t == 4) {
            kw = 'l';
        } else if (t == 1) {
            kw = 'p';
        } else if (is_3d_cell(t)) {
            st = fail(STM_AIO_ERROR_UNSUPPORTED, err, err_size,
                      "OBJ cannot hold 3D cells (cell %lu has VTK type %u); write a .pc2 "
                      "instead",
                      (unsigned long)c, t);
            goto bad;
        } else {
            st = fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                      "cell %lu has unknown type %u", (unsigned long)c, t);
            goto bad;
        }
        /* keyword + n * (space + up to 10 digits) + newline */
        if (!reserve((void **)&text, &cap, len + 2 + (size_t)n * 11 + 1, 1)) {
            st = fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                      "out of memory formatting the faces");
            goto bad;
        }
        text[len++] = kw;
        for (k = offsets[c]; k < offsets[c + 1]; ++k) {
            char digits[12];
            int nd = 0;
            uint64_t v;
            if (conn[k] >= num_vertices) {
                st = fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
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

static stm_aio_status check_finite_frame(const float *xyz, uint32_t num_vertices,
                                         uint64_t frame, char *err, size_t err_size)
{
    size_t i, n = (size_t)num_vertices * 3;
    for (i = 0; i < n; ++i)
        if (!isfinite(xyz[i]))
            return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                        "frame %llu, vertex %lu: non-finite %s coordinate",
                        (unsigned long long)frame, (unsigned long)(i / 3),
                        axis_name(i % 3));
    return STM_AIO_OK;
}

/* Write one OBJ file at `path` (no renaming here). */
static stm_aio_status write_obj_text_file(const char *path, uint32_t num_vertices,
                                          const float *xyz, const char *faces,
                                          size_t faces_len, char *err, size_t err_size)
{
    FILE *fp = fopen(path, "wb");
    uint32_t v;
    int ok = 1;
    if (!fp)
        return fail(STM_AIO_ERROR_IO, err, err_size, "cannot create %s: %s", path,
                    strerror(errno));
    for (v = 0; v < num_vertices && ok; ++v)
        ok = fprintf(fp, "v %.9g %.9g %.9g\n", (double)xyz[3 * (size_t)v],
                     (double)xyz[3 * (size_t)v + 1], (double)xyz[3 * (size_t)v + 2]) > 0;
    if (ok && faces_len)
        ok = fwrite(faces, 1, faces_len, fp) == faces_len;
    if (!ok) {
        int e = errno;
        fclose(fp);
        remove(path);
        return fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s", path,
                    strerror(e));
    }
    if (fclose(fp) != 0) {
        int e = errno;
        remove(path);
        return fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s", path,
                    strerror(e));
    }
    return STM_AIO_OK;
}

stm_aio_status stm_aio_write_obj(const char *path, uint32_t num_vertices,
                                 const float *xyz, size_t num_cells,
                                 const uint8_t *cell_types, const uint32_t *cell_offsets,
                                 const uint32_t *connectivity, char *err, size_t err_size)
{
    char *faces, *partial;
    size_t faces_len;
    stm_aio_status st;
    if (!path || !xyz || num_vertices == 0)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "stm_aio_write_obj: NULL path or frame, or no vertex");
    st = check_finite_frame(xyz, num_vertices, 0, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    st = cells_to_obj_text(num_vertices, num_cells, cell_types, cell_offsets, connectivity,
                           &faces, &faces_len, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    partial = concat(path, ".partial");
    if (!partial) {
        free(faces);
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    st = write_obj_text_file(partial, num_vertices, xyz, faces, faces_len, err, err_size);
    free(faces);
    if (st == STM_AIO_OK && rename(partial, path) != 0) {
        st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot rename %s to %s: %s", partial,
                  path, strerror(errno));
        remove(partial);
    }
    free(partial);
    if (st == STM_AIO_OK)
        clear_err(err, err_size);
    return st;
}

/* ---------------------------------------------------------------------------------
 * Streaming reader
 * ------------------------------------------------------------------------------ */

struct stm_aio_reader {
    stm_aio_format format;
    char *path;
    uint32_t num_vertices;
    uint64_t num_frames;
    uint64_t next;
    /* PC2 and MDD */
    FILE *fp;
    uint64_t data_offset;
    int big_endian;
    float pc2_start, pc2_rate;
    float *mdd_times;
    /* OBJ sequence */
    char **files;
    size_t num_files;
    stm_aio_mesh mesh;
};

static const unsigned char pc2_signature[12] = {'P', 'O', 'I', 'N', 'T', 'C',
                                                'A', 'C', 'H', 'E', '2', 0};

void stm_aio_reader_close(stm_aio_reader *r)
{
    size_t i;
    if (!r)
        return;
    if (r->fp)
        fclose(r->fp);
    free(r->mdd_times);
    for (i = 0; i < r->num_files; ++i)
        free(r->files[i]);
    free(r->files);
    stm_aio_mesh_free(&r->mesh);
    free(r->path);
    free(r);
}

/* Open `path` for binary reading and get its size; it must be a regular file. */
static stm_aio_status open_sized(const char *path, FILE **fp_out, uint64_t *size,
                                 char *err, size_t err_size)
{
    struct stat sb;
    FILE *fp = fopen(path, "rb");
    *fp_out = NULL;
    if (!fp)
        return fail(STM_AIO_ERROR_IO, err, err_size, "cannot open %s: %s", path,
                    strerror(errno));
    if (fstat(fileno(fp), &sb) != 0) {
        int e = errno;
        fclose(fp);
        return fail(STM_AIO_ERROR_IO, err, err_size, "cannot stat %s: %s", path,
                    strerror(e));
    }
    if (!S_ISREG(sb.st_mode)) {
        fclose(fp);
        return fail(STM_AIO_ERROR_IO, err, err_size, "%s is not a regular file", path);
    }
    *size = (uint64_t)sb.st_size;
    *fp_out = fp;
    return STM_AIO_OK;
}

/* Check that `data_bytes` holds exactly `frames` frames of `frame_bytes` bytes. */
static stm_aio_status check_data_size(const char *path, const char *fmt_name,
                                      uint64_t frames, uint32_t points,
                                      uint64_t frame_bytes, uint64_t data_bytes,
                                      uint64_t file_size, char *err, size_t err_size)
{
    uint64_t complete = data_bytes / frame_bytes;
    if (complete < frames)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: truncated %s data (or a bad header): the header announces %llu "
                    "frames of %lu points (%.0f bytes of data) but the file (%llu bytes) "
                    "holds only %llu complete frames",
                    path, fmt_name, (unsigned long long)frames, (unsigned long)points,
                    (double)frames * (double)frame_bytes, (unsigned long long)file_size,
                    (unsigned long long)complete);
    if (data_bytes != frames * frame_bytes)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: malformed %s header: the file has %llu bytes after the %llu "
                    "announced frames of %lu points",
                    path, fmt_name,
                    (unsigned long long)(data_bytes - frames * frame_bytes),
                    (unsigned long long)frames, (unsigned long)points);
    return STM_AIO_OK;
}

static stm_aio_status open_pc2(stm_aio_reader *r, char *err, size_t err_size)
{
    unsigned char h[32];
    uint64_t size;
    int32_t version, points, samples;
    stm_aio_status st = open_sized(r->path, &r->fp, &size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    if (size < 32 || fread(h, 1, 32, r->fp) != 32)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: too short for a PC2 header (%llu bytes, need 32)", r->path,
                    (unsigned long long)size);
    if (memcmp(h, pc2_signature, 12) != 0)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: not a PC2 file (the signature is not \"POINTCACHE2\")", r->path);
    version = as_int32(load_le32(h + 12));
    points = as_int32(load_le32(h + 16));
    r->pc2_start = bits_to_float(load_le32(h + 20));
    r->pc2_rate = bits_to_float(load_le32(h + 24));
    samples = as_int32(load_le32(h + 28));
    if (version != 1)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: unsupported PC2 version %ld (expected 1)", r->path, (long)version);
    if (points <= 0)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: malformed PC2 header: point count %ld", r->path, (long)points);
    if (samples < 0)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: malformed PC2 header: sample count %ld", r->path, (long)samples);
    if (!isfinite(r->pc2_start) || !isfinite(r->pc2_rate))
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: malformed PC2 header: non-finite start frame or sample rate",
                    r->path);
    st = check_data_size(r->path, "PC2", (uint64_t)samples, (uint32_t)points,
                         (uint64_t)points * 12u, size - 32, size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    r->num_vertices = (uint32_t)points;
    r->num_frames = (uint64_t)samples;
    r->data_offset = 32;
    r->big_endian = 0;
    return STM_AIO_OK;
}

static stm_aio_status open_mdd(stm_aio_reader *r, char *err, size_t err_size)
{
    unsigned char h[8];
    uint64_t size, after_times, i;
    int32_t frames, points;
    unsigned char *tbuf;
    stm_aio_status st = open_sized(r->path, &r->fp, &size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    if (size < 8 || fread(h, 1, 8, r->fp) != 8)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: too short for an MDD header (%llu bytes, need 8)", r->path,
                    (unsigned long long)size);
    frames = as_int32(load_be32(h));
    points = as_int32(load_be32(h + 4));
    if (frames < 0)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: malformed MDD header: frame count %ld", r->path, (long)frames);
    if (points <= 0)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: malformed MDD header: point count %ld", r->path, (long)points);
    if ((uint64_t)frames * 4u > size - 8)
        return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                    "%s: truncated or malformed MDD: the header announces %ld frames but "
                    "the file (%llu bytes) cannot even hold their times",
                    r->path, (long)frames, (unsigned long long)size);
    after_times = size - 8 - (uint64_t)frames * 4u;
    st = check_data_size(r->path, "MDD", (uint64_t)frames, (uint32_t)points,
                         (uint64_t)points * 12u, after_times, size, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    r->mdd_times = (float *)malloc(frames > 0 ? (size_t)frames * sizeof(float) : 1);
    tbuf = (unsigned char *)r->mdd_times;
    if (!tbuf)
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                    "%s: out of memory for the frame times", r->path);
    if (frames > 0 && fread(tbuf, 4, (size_t)frames, r->fp) != (size_t)frames)
        return fail(STM_AIO_ERROR_IO, err, err_size, "%s: cannot read the frame times",
                    r->path);
    for (i = 0; i < (uint64_t)frames; ++i) {
        float t = bits_to_float(load_be32(tbuf + 4 * i));
        if (!isfinite(t))
            return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                        "%s: malformed MDD: the time of frame %llu is not finite", r->path,
                        (unsigned long long)i);
        r->mdd_times[i] = t;
    }
    r->num_vertices = (uint32_t)points;
    r->num_frames = (uint64_t)frames;
    r->data_offset = 8 + (uint64_t)frames * 4u;
    r->big_endian = 1;
    return STM_AIO_OK;
}

static int has_glob_chars(const char *s)
{
    return strpbrk(s, "*?[") != NULL;
}

static int add_file(stm_aio_reader *r, size_t *cap, const char *path)
{
    char *d;
    if (!reserve((void **)&r->files, cap, r->num_files + 1, sizeof *r->files))
        return 0;
    d = dup_string(path);
    if (!d)
        return 0;
    r->files[r->num_files++] = d;
    return 1;
}

static stm_aio_status list_obj_files(stm_aio_reader *r, char *err, size_t err_size)
{
    struct stat sb;
    size_t cap = 0;
    if (stat(r->path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
        DIR *d = opendir(r->path);
        struct dirent *de;
        size_t plen = strlen(r->path);
        int need_slash = plen > 0 && r->path[plen - 1] != '/';
        if (!d)
            return fail(STM_AIO_ERROR_IO, err, err_size, "cannot list %s: %s", r->path,
                        strerror(errno));
        while ((de = readdir(d)) != NULL) {
            char *full;
            size_t nlen;
            struct stat fsb;
            if (de->d_name[0] == '.' || !stm_aio_ends_with_ci(de->d_name, ".obj"))
                continue;
            nlen = strlen(de->d_name);
            full = (char *)malloc(plen + 1 + nlen + 1);
            if (!full) {
                closedir(d);
                return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
            }
            memcpy(full, r->path, plen);
            if (need_slash)
                full[plen] = '/';
            memcpy(full + plen + (need_slash ? 1 : 0), de->d_name, nlen + 1);
            if (stat(full, &fsb) != 0 || !S_ISREG(fsb.st_mode)) {
                free(full);
                continue;
            }
            if (!add_file(r, &cap, full)) {
                free(full);
                closedir(d);
                return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
            }
            free(full);
        }
        closedir(d);
        if (r->num_files == 0)
            return fail(STM_AIO_ERROR_IO, err, err_size, "no .obj file in directory %s",
                        r->path);
    } else if (stat(r->path, &sb) == 0 && !S_ISDIR(sb.st_mode)) {
        /* An existing file, even if its name has glob characters: one frame. */
        if (!add_file(r, &cap, r->path))
            return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    } else if (has_glob_chars(r->path)) {
        glob_t g;
        size_t i;
        int rc = glob(r->path, 0, NULL, &g);
        if (rc == GLOB_NOMATCH)
            return fail(STM_AIO_ERROR_IO, err, err_size, "no file matches %s", r->path);
        if (rc != 0) {
            if (rc != GLOB_NOSPACE)
                globfree(&g);
            return fail(rc == GLOB_NOSPACE ? STM_AIO_ERROR_OUT_OF_MEMORY : STM_AIO_ERROR_IO,
                        err, err_size, "cannot expand the pattern %s", r->path);
        }
        for (i = 0; i < g.gl_pathc; ++i) {
            struct stat fsb;
            if (stat(g.gl_pathv[i], &fsb) == 0 && S_ISDIR(fsb.st_mode))
                continue;
            if (!add_file(r, &cap, g.gl_pathv[i])) {
                globfree(&g);
                return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
            }
        }
        globfree(&g);
        if (r->num_files == 0)
            return fail(STM_AIO_ERROR_IO, err, err_size, "no file matches %s", r->path);
    } else {
        return fail(STM_AIO_ERROR_IO, err, err_size, "cannot open %s: %s", r->path,
                    strerror(ENOENT));
    }
    qsort(r->files, r->num_files, sizeof *r->files, natural_compare_qsort);
    return STM_AIO_OK;
}

static stm_aio_status open_obj_sequence(stm_aio_reader *r, char *err, size_t err_size)
{
    stm_aio_status st = list_obj_files(r, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    st = stm_aio_read_obj(r->files[0], &r->mesh, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    r->num_vertices = r->mesh.num_vertices;
    r->num_frames = r->num_files;
    return STM_AIO_OK;
}

static stm_aio_format guess_format(const char *path)
{
    struct stat sb;
    int exists = stat(path, &sb) == 0;
    if (exists && S_ISDIR(sb.st_mode))
        return STM_AIO_FORMAT_OBJ_SEQUENCE;
    if (stm_aio_ends_with_ci(path, ".pc2"))
        return STM_AIO_FORMAT_PC2;
    if (stm_aio_ends_with_ci(path, ".mdd"))
        return STM_AIO_FORMAT_MDD;
    if (stm_aio_ends_with_ci(path, ".obj") || (!exists && has_glob_chars(path)))
        return STM_AIO_FORMAT_OBJ_SEQUENCE;
    if (exists) {
        unsigned char sig[12];
        FILE *fp = fopen(path, "rb");
        int is_pc2 = 0;
        if (fp) {
            is_pc2 = fread(sig, 1, 12, fp) == 12 && memcmp(sig, pc2_signature, 12) == 0;
            fclose(fp);
        }
        if (is_pc2)
            return STM_AIO_FORMAT_PC2;
    }
    return STM_AIO_FORMAT_AUTO; /* unknown */
}

stm_aio_status stm_aio_reader_open(stm_aio_reader **out, const char *path,
                                   stm_aio_format format, char *err, size_t err_size)
{
    stm_aio_reader *r;
    stm_aio_status st;
    if (!out)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "out is NULL");
    *out = NULL;
    if (!path || !*path)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "empty path");
    if (format == STM_AIO_FORMAT_AUTO) {
        format = guess_format(path);
        if (format == STM_AIO_FORMAT_AUTO) {
            struct stat sb;
            if (stat(path, &sb) != 0)
                return fail(STM_AIO_ERROR_IO, err, err_size, "cannot open %s: %s", path,
                            strerror(errno));
            return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                        "%s: unknown animation format (expected .pc2, .mdd, or a "
                        "directory or glob of .obj frames)",
                        path);
        }
    }
    if (format != STM_AIO_FORMAT_PC2 && format != STM_AIO_FORMAT_MDD &&
        format != STM_AIO_FORMAT_OBJ_SEQUENCE)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "unknown format %d",
                    (int)format);
    r = (stm_aio_reader *)calloc(1, sizeof *r);
    if (!r || !(r->path = dup_string(path))) {
        free(r);
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    r->format = format;
    if (format == STM_AIO_FORMAT_PC2)
        st = open_pc2(r, err, err_size);
    else if (format == STM_AIO_FORMAT_MDD)
        st = open_mdd(r, err, err_size);
    else
        st = open_obj_sequence(r, err, err_size);
    if (st != STM_AIO_OK) {
        stm_aio_reader_close(r);
        return st;
    }
    if (st == STM_AIO_OK && r->fp &&
        fseeko(r->fp, (off_t)r->data_offset, SEEK_SET) != 0) {
        st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot seek in %s: %s", path,
                  strerror(errno));
        stm_aio_reader_close(r);
        return st;
    }
    *out = r;
    clear_err(err, err_size);
    return STM_AIO_OK;
}

stm_aio_format stm_aio_reader_format(const stm_aio_reader *r)
{
    return r ? r->format : STM_AIO_FORMAT_AUTO;
}

uint32_t stm_aio_reader_num_vertices(const stm_aio_reader *r)
{
    return r ? r->num_vertices : 0;
}

uint64_t stm_aio_reader_num_frames(const stm_aio_reader *r)
{
    return r ? r->num_frames : 0;
}

int stm_aio_reader_has_times(const stm_aio_reader *r)
{
    return r && (r->format == STM_AIO_FORMAT_PC2 || r->format == STM_AIO_FORMAT_MDD);
}

double stm_aio_reader_frame_time(const stm_aio_reader *r, uint64_t frame)
{
    if (!r || frame >= r->num_frames)
        return 0.0;
    if (r->format == STM_AIO_FORMAT_PC2)
        return (double)r->pc2_start + (double)frame * (double)r->pc2_rate;
    if (r->format == STM_AIO_FORMAT_MDD)
        return (double)r->mdd_times[frame];
    return (double)frame;
}

int stm_aio_reader_pc2_timing(const stm_aio_reader *r, float *start, float *rate)
{
    int is_pc2 = r && r->format == STM_AIO_FORMAT_PC2;
    if (start)
        *start = is_pc2 ? r->pc2_start : 0.0f;
    if (rate)
        *rate = is_pc2 ? r->pc2_rate : 0.0f;
    return is_pc2;
}

const stm_aio_mesh *stm_aio_reader_mesh(const stm_aio_reader *r)
{
    return r && r->format == STM_AIO_FORMAT_OBJ_SEQUENCE ? &r->mesh : NULL;
}

uint64_t stm_aio_reader_tell(const stm_aio_reader *r)
{
    return r ? r->next : 0;
}

stm_aio_status stm_aio_reader_seek(stm_aio_reader *r, uint64_t frame, char *err,
                                   size_t err_size)
{
    if (!r)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "reader is NULL");
    if (frame > r->num_frames)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "frame %llu is beyond the %llu frames of %s",
                    (unsigned long long)frame, (unsigned long long)r->num_frames, r->path);
    if (r->fp) {
        uint64_t off = r->data_offset + frame * (uint64_t)r->num_vertices * 12u;
        if (fseeko(r->fp, (off_t)off, SEEK_SET) != 0)
            return fail(STM_AIO_ERROR_IO, err, err_size, "cannot seek in %s: %s", r->path,
                        strerror(errno));
    }
    r->next = frame;
    clear_err(err, err_size);
    return STM_AIO_OK;
}

/* Compare the cells of an OBJ frame with those of the first frame. */
static stm_aio_status compare_cells(const stm_aio_reader *r, const stm_aio_mesh *m,
                                    const char *file, char *err, size_t err_size)
{
    const stm_aio_mesh *f0 = &r->mesh;
    size_t c;
    if (m->num_vertices != f0->num_vertices)
        return fail(STM_AIO_ERROR_MISMATCH, err, err_size,
                    "%s: %lu vertices, but the first frame %s has %lu", file,
                    (unsigned long)m->num_vertices, r->files[0],
                    (unsigned long)f0->num_vertices);
    if (m->num_cells != f0->num_cells)
        return fail(STM_AIO_ERROR_MISMATCH, err, err_size,
                    "%s: %lu faces, but the first frame %s has %lu", file,
                    (unsigned long)m->num_cells, r->files[0],
                    (unsigned long)f0->num_cells);
    for (c = 0; c < m->num_cells; ++c) {
        uint32_t a0 = f0->cell_offsets[c], a1 = f0->cell_offsets[c + 1];
        uint32_t b0 = m->cell_offsets[c], b1 = m->cell_offsets[c + 1];
        if (a1 - a0 != b1 - b0 ||
            memcmp(f0->connectivity + a0, m->connectivity + b0,
                   (size_t)(a1 - a0) * sizeof(uint32_t)) != 0)
            return fail(STM_AIO_ERROR_MISMATCH, err, err_size,
                        "%s: face %lu differs from the first frame %s (the faces must be "
                        "the same in every frame)",
                        file, (unsigned long)c, r->files[0]);
    }
    return STM_AIO_OK;
}

static stm_aio_status read_obj_frames(stm_aio_reader *r, float *xyz, size_t count,
                                      char *err, size_t err_size)
{
    size_t i, n = (size_t)r->num_vertices * 3;
    for (i = 0; i < count; ++i) {
        uint64_t frame = r->next;
        const char *file = r->files[frame];
        if (frame == 0) {
            memcpy(xyz + i * n, r->mesh.positions, n * sizeof(float));
        } else {
            stm_aio_mesh m;
            stm_aio_status st = stm_aio_read_obj(file, &m, err, err_size);
            if (st != STM_AIO_OK)
                return st;
            st = compare_cells(r, &m, file, err, err_size);
            if (st == STM_AIO_OK)
                memcpy(xyz + i * n, m.positions, n * sizeof(float));
            stm_aio_mesh_free(&m);
            if (st != STM_AIO_OK)
                return st;
        }
        r->next++;
    }
    return STM_AIO_OK;
}

stm_aio_status stm_aio_reader_read(stm_aio_reader *r, float *xyz, size_t max_frames,
                                   size_t *frames_read, char *err, size_t err_size)
{
    uint64_t left;
    size_t count, n, i;
    stm_aio_status st;
    if (frames_read)
        *frames_read = 0;
    if (!r || (!xyz && max_frames > 0))
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "stm_aio_reader_read: NULL reader or buffer");
    left = r->num_frames - r->next;
    count = left < (uint64_t)max_frames ? (size_t)left : max_frames;
    n = (size_t)r->num_vertices * 3;
    if (count == 0) {
        clear_err(err, err_size);
        return STM_AIO_OK;
    }
    if (r->format == STM_AIO_FORMAT_OBJ_SEQUENCE) {
        st = read_obj_frames(r, xyz, count, err, err_size);
        if (st != STM_AIO_OK)
            return st;
    } else {
        unsigned char *bytes = (unsigned char *)xyz;
        size_t got = fread(bytes, 4 * n, count, r->fp);
        if (got != count)
            return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                        "%s: cannot read frame %llu (the file is shorter than its header "
                        "says; was it changed while reading?)",
                        r->path, (unsigned long long)(r->next + got));
        /* Decode in place: each float is read from its own 4 bytes before they are
         * overwritten. */
        for (i = 0; i < count * n; ++i) {
            uint32_t u = r->big_endian ? load_be32(bytes + 4 * i) : load_le32(bytes + 4 * i);
            float f = bits_to_float(u);
            if (!isfinite(f)) {
                size_t in_frame = i % n;
                return fail(STM_AIO_ERROR_FORMAT, err, err_size,
                            "%s: frame %llu, vertex %lu: non-finite %s coordinate (%s)",
                            r->path, (unsigned long long)(r->next + i / n),
                            (unsigned long)(in_frame / 3), axis_name(in_frame % 3),
                            isnan(f) ? "NaN" : "Inf");
            }
            xyz[i] = f;
        }
        r->next += count;
    }
    if (frames_read)
        *frames_read = count;
    clear_err(err, err_size);
    return STM_AIO_OK;
}

/* ---------------------------------------------------------------------------------
 * PC2 writer
 * ------------------------------------------------------------------------------ */

struct stm_aio_pc2_writer {
    FILE *fp;
    char *path;
    char *partial;
    uint32_t num_vertices;
    uint64_t num_frames;
    uint64_t written;
    int failed;
    unsigned char *buf; /* one frame */
};

static void pc2_writer_destroy(stm_aio_pc2_writer *w, int remove_partial)
{
    if (w->fp)
        fclose(w->fp);
    if (remove_partial && w->partial)
        remove(w->partial);
    free(w->path);
    free(w->partial);
    free(w->buf);
    free(w);
}

void stm_aio_pc2_writer_abort(stm_aio_pc2_writer *w)
{
    if (w)
        pc2_writer_destroy(w, 1);
}

stm_aio_status stm_aio_pc2_writer_open(stm_aio_pc2_writer **out, const char *path,
                                       uint32_t num_vertices, uint64_t num_frames,
                                       float start, float rate, char *err,
                                       size_t err_size)
{
    stm_aio_pc2_writer *w;
    unsigned char h[32];
    if (!out)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "out is NULL");
    *out = NULL;
    if (!path || !*path || num_vertices == 0)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "PC2 writer: empty path or no vertex");
    if (num_vertices > 0x7fffffffu || num_frames > 0x7fffffffu)
        return fail(STM_AIO_ERROR_UNSUPPORTED, err, err_size,
                    "PC2 cannot hold %lu vertices x %llu frames (int32 counts)",
                    (unsigned long)num_vertices, (unsigned long long)num_frames);
    if ((uint64_t)num_vertices * 12u > (uint64_t)((size_t)-1))
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "frame too large");
    w = (stm_aio_pc2_writer *)calloc(1, sizeof *w);
    if (!w)
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    w->path = dup_string(path);
    w->partial = concat(path, ".partial");
    w->buf = (unsigned char *)malloc((size_t)num_vertices * 12u);
    if (!w->path || !w->partial || !w->buf) {
        free(w->partial);
        w->partial = NULL; /* nothing created yet */
        pc2_writer_destroy(w, 0);
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    w->num_vertices = num_vertices;
    w->num_frames = num_frames;
    w->fp = fopen(w->partial, "wb");
    if (!w->fp) {
        stm_aio_status st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot create %s: %s",
                                 w->partial, strerror(errno));
        pc2_writer_destroy(w, 0);
        return st;
    }
    memcpy(h, pc2_signature, 12);
    store_le32(h + 12, 1);
    store_le32(h + 16, num_vertices);
    store_le32(h + 20, float_to_bits(start));
    store_le32(h + 24, float_to_bits(rate));
    store_le32(h + 28, (uint32_t)num_frames);
    if (fwrite(h, 1, 32, w->fp) != 32) {
        stm_aio_status st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s",
                                 w->partial, strerror(errno));
        pc2_writer_destroy(w, 1);
        return st;
    }
    *out = w;
    clear_err(err, err_size);
    return STM_AIO_OK;
}

stm_aio_status stm_aio_pc2_writer_write(stm_aio_pc2_writer *w, const float *xyz,
                                        size_t num_frames, char *err, size_t err_size)
{
    size_t f, i, n;
    if (!w || (!xyz && num_frames > 0))
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "PC2 writer: NULL writer or frames");
    if (w->failed)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "PC2 writer: an earlier write failed");
    if (num_frames > w->num_frames - w->written) {
        w->failed = 1;
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "PC2 writer: more frames than the %llu announced",
                    (unsigned long long)w->num_frames);
    }
    n = (size_t)w->num_vertices * 3;
    for (f = 0; f < num_frames; ++f) {
        const float *src = xyz + f * n;
        if (check_finite_frame(src, w->num_vertices, w->written, err, err_size) !=
            STM_AIO_OK) {
            w->failed = 1;
            return STM_AIO_ERROR_INVALID_ARGUMENT;
        }
        for (i = 0; i < n; ++i)
            store_le32(w->buf + 4 * i, float_to_bits(src[i]));
        if (fwrite(w->buf, 4, n, w->fp) != n) {
            w->failed = 1;
            return fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s",
                        w->partial, strerror(errno));
        }
        w->written++;
    }
    clear_err(err, err_size);
    return STM_AIO_OK;
}

stm_aio_status stm_aio_pc2_writer_close(stm_aio_pc2_writer *w, char *err, size_t err_size)
{
    stm_aio_status st = STM_AIO_OK;
    FILE *fp;
    if (!w)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "writer is NULL");
    if (w->failed) {
        st = fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                  "PC2 writer: an earlier write failed; %s removed", w->partial);
        pc2_writer_destroy(w, 1);
        return st;
    }
    if (w->written != w->num_frames) {
        st = fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                  "PC2 writer: %llu of the %llu announced frames written; %s removed",
                  (unsigned long long)w->written, (unsigned long long)w->num_frames,
                  w->partial);
        pc2_writer_destroy(w, 1);
        return st;
    }
    fp = w->fp;
    w->fp = NULL;
    if (fclose(fp) != 0) {
        st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s", w->partial,
                  strerror(errno));
        pc2_writer_destroy(w, 1);
        return st;
    }
    if (rename(w->partial, w->path) != 0) {
        st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot rename %s to %s: %s",
                  w->partial, w->path, strerror(errno));
        pc2_writer_destroy(w, 1);
        return st;
    }
    pc2_writer_destroy(w, 0);
    clear_err(err, err_size);
    return STM_AIO_OK;
}

/* ---------------------------------------------------------------------------------
 * MDD (one shot: the frame times come before every position)
 * ------------------------------------------------------------------------------ */

stm_aio_status stm_aio_write_mdd(const char *path, uint32_t num_vertices, uint64_t num_frames,
                                 const float *xyz, const float *times, char *err,
                                 size_t err_size)
{
    unsigned char *buf;
    char *partial;
    FILE *fp;
    size_t n = 3 * (size_t)num_vertices, i;
    uint64_t f;
    stm_aio_status st = STM_AIO_OK;
    if (!path || !*path || num_vertices == 0 || num_frames == 0 || !xyz)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "MDD writer: empty path, no vertex, no frame or no data");
    if (num_vertices > 0x7fffffffu || num_frames > 0x7fffffffu)
        return fail(STM_AIO_ERROR_UNSUPPORTED, err, err_size,
                    "MDD cannot hold %lu vertices x %llu frames (int32 counts)",
                    (unsigned long)num_vertices, (unsigned long long)num_frames);
    for (f = 0; f < num_frames; ++f) {
        if (times && !isfinite(times[f]))
            return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                        "MDD writer: the time of frame %llu is not finite",
                        (unsigned long long)f);
        if (check_finite_frame(xyz + f * n, num_vertices, f, err, err_size) != STM_AIO_OK)
            return STM_AIO_ERROR_INVALID_ARGUMENT;
    }
    partial = concat(path, ".partial");
    buf = (unsigned char *)malloc(n * 4 > 8 ? n * 4 : 8);
    if (!partial || !buf) {
        free(partial);
        free(buf);
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    fp = fopen(partial, "wb");
    if (!fp) {
        st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot create %s: %s", partial,
                  strerror(errno));
        free(partial);
        free(buf);
        return st;
    }
    store_be32(buf, (uint32_t)num_frames);
    store_be32(buf + 4, num_vertices);
    if (fwrite(buf, 1, 8, fp) != 8)
        st = STM_AIO_ERROR_IO;
    for (f = 0; st == STM_AIO_OK && f < num_frames; ++f) {
        store_be32(buf, float_to_bits(times ? times[f] : (float)f));
        if (fwrite(buf, 1, 4, fp) != 4)
            st = STM_AIO_ERROR_IO;
    }
    for (f = 0; st == STM_AIO_OK && f < num_frames; ++f) {
        const float *src = xyz + f * n;
        for (i = 0; i < n; ++i)
            store_be32(buf + 4 * i, float_to_bits(src[i]));
        if (fwrite(buf, 4, n, fp) != n)
            st = STM_AIO_ERROR_IO;
    }
    if (fclose(fp) != 0)
        st = STM_AIO_ERROR_IO;
    if (st == STM_AIO_OK && rename(partial, path) != 0)
        st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot rename %s to %s: %s", partial,
                  path, strerror(errno));
    else if (st != STM_AIO_OK)
        fail(st, err, err_size, "cannot write %s: %s", partial, strerror(errno));
    if (st != STM_AIO_OK)
        remove(partial);
    else
        clear_err(err, err_size);
    free(partial);
    free(buf);
    return st;
}

/* ---------------------------------------------------------------------------------
 * Directory of OBJ frames
 * ------------------------------------------------------------------------------ */

struct stm_aio_obj_dir_writer {
    char *dir;
    char *tmpdir;
    uint32_t num_vertices;
    char *faces;
    size_t faces_len;
    uint64_t next_index;
    int failed;
};

/* Remove the files of a directory we created, then the directory. */
static void remove_tree_flat(const char *dir)
{
    DIR *d = opendir(dir);
    if (d) {
        struct dirent *de;
        size_t dlen = strlen(dir);
        while ((de = readdir(d)) != NULL) {
            char *full;
            if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
                continue;
            full = (char *)malloc(dlen + 1 + strlen(de->d_name) + 1);
            if (!full)
                continue;
            memcpy(full, dir, dlen);
            full[dlen] = '/';
            strcpy(full + dlen + 1, de->d_name);
            remove(full);
            free(full);
        }
        closedir(d);
    }
    rmdir(dir);
}

static void obj_dir_writer_destroy(stm_aio_obj_dir_writer *w, int remove_tmp)
{
    if (remove_tmp && w->tmpdir)
        remove_tree_flat(w->tmpdir);
    free(w->dir);
    free(w->tmpdir);
    free(w->faces);
    free(w);
}

void stm_aio_obj_dir_writer_abort(stm_aio_obj_dir_writer *w)
{
    if (w)
        obj_dir_writer_destroy(w, 1);
}

static int dir_is_empty(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *de;
    int empty = 1;
    if (!d)
        return 0;
    while ((de = readdir(d)) != NULL)
        if (strcmp(de->d_name, ".") != 0 && strcmp(de->d_name, "..") != 0) {
            empty = 0;
            break;
        }
    closedir(d);
    return empty;
}

stm_aio_status stm_aio_obj_dir_writer_open(stm_aio_obj_dir_writer **out, const char *dir,
                                           uint32_t num_vertices, size_t num_cells,
                                           const uint8_t *cell_types,
                                           const uint32_t *cell_offsets,
                                           const uint32_t *connectivity,
                                           uint64_t first_index, char *err,
                                           size_t err_size)
{
    stm_aio_obj_dir_writer *w;
    struct stat sb;
    stm_aio_status st;
    size_t len;
    unsigned attempt;
    if (!out)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "out is NULL");
    *out = NULL;
    if (!dir || !*dir || num_vertices == 0)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "OBJ directory writer: empty path or no vertex");
    w = (stm_aio_obj_dir_writer *)calloc(1, sizeof *w);
    if (!w || !(w->dir = dup_string(dir))) {
        free(w);
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    len = strlen(w->dir);
    while (len > 1 && w->dir[len - 1] == '/')
        w->dir[--len] = '\0';
    if (stat(w->dir, &sb) == 0) {
        if (!S_ISDIR(sb.st_mode)) {
            st = fail(STM_AIO_ERROR_IO, err, err_size,
                      "%s exists and is not a directory", w->dir);
            obj_dir_writer_destroy(w, 0);
            return st;
        }
        if (!dir_is_empty(w->dir)) {
            st = fail(STM_AIO_ERROR_IO, err, err_size,
                      "%s exists and is not empty (refusing to mix frames)", w->dir);
            obj_dir_writer_destroy(w, 0);
            return st;
        }
    }
    st = cells_to_obj_text(num_vertices, num_cells, cell_types, cell_offsets,
                           connectivity, &w->faces, &w->faces_len, err, err_size);
    if (st != STM_AIO_OK) {
        obj_dir_writer_destroy(w, 0);
        return st;
    }
    w->tmpdir = (char *)malloc(len + 32);
    if (!w->tmpdir) {
        obj_dir_writer_destroy(w, 0);
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    for (attempt = 0;; ++attempt) {
        if (attempt == 0)
            sprintf(w->tmpdir, "%s.partial", w->dir);
        else
            sprintf(w->tmpdir, "%s.partial.%u", w->dir, attempt);
        if (mkdir(w->tmpdir, 0777) == 0)
            break;
        if (errno != EEXIST || attempt >= 1000) {
            st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot create directory %s: %s",
                      w->tmpdir, strerror(errno));
            free(w->tmpdir);
            w->tmpdir = NULL;
            obj_dir_writer_destroy(w, 0);
            return st;
        }
    }
    w->num_vertices = num_vertices;
    w->next_index = first_index;
    *out = w;
    clear_err(err, err_size);
    return STM_AIO_OK;
}

stm_aio_status stm_aio_obj_dir_writer_write(stm_aio_obj_dir_writer *w, const float *xyz,
                                            size_t num_frames, char *err, size_t err_size)
{
    size_t f, n;
    char *file;
    if (!w || (!xyz && num_frames > 0))
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "OBJ directory writer: NULL writer or frames");
    if (w->failed)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                    "OBJ directory writer: an earlier write failed");
    n = (size_t)w->num_vertices * 3;
    file = (char *)malloc(strlen(w->tmpdir) + 48);
    if (!file)
        return fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    for (f = 0; f < num_frames; ++f) {
        stm_aio_status st = check_finite_frame(xyz + f * n, w->num_vertices,
                                               w->next_index, err, err_size);
        if (st == STM_AIO_OK) {
            sprintf(file, "%s/frame_%05llu.obj", w->tmpdir,
                    (unsigned long long)w->next_index);
            st = write_obj_text_file(file, w->num_vertices, xyz + f * n, w->faces,
                                     w->faces_len, err, err_size);
        }
        if (st != STM_AIO_OK) {
            w->failed = 1;
            free(file);
            return st;
        }
        w->next_index++;
    }
    free(file);
    clear_err(err, err_size);
    return STM_AIO_OK;
}

stm_aio_status stm_aio_obj_dir_writer_close(stm_aio_obj_dir_writer *w, char *err,
                                            size_t err_size)
{
    stm_aio_status st;
    if (!w)
        return fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size, "writer is NULL");
    if (w->failed) {
        st = fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                  "OBJ directory writer: an earlier write failed; %s removed", w->tmpdir);
        obj_dir_writer_destroy(w, 1);
        return st;
    }
    if (rename(w->tmpdir, w->dir) != 0) {
        st = fail(STM_AIO_ERROR_IO, err, err_size, "cannot rename %s to %s: %s", w->tmpdir,
                  w->dir, strerror(errno));
        obj_dir_writer_destroy(w, 1);
        return st;
    }
    obj_dir_writer_destroy(w, 0);
    clear_err(err, err_size);
    return STM_AIO_OK;
}
