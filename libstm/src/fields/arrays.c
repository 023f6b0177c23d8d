/*
 * arrays.c - the array directory, the stored blocks' records and the encoder's set of
 * arrays (arrays.h; the bytes are in docs/format.md, "Arrays").
 */
#include "fields/arrays.h"
#include "format/container.h"

#include <float.h>
#include <math.h>

size_t stm_dtype_size(stm_dtype dtype)
{
    switch (dtype) {
    case STM_DTYPE_INT8:
    case STM_DTYPE_UINT8: return 1;
    case STM_DTYPE_INT16:
    case STM_DTYPE_UINT16: return 2;
    case STM_DTYPE_INT32:
    case STM_DTYPE_UINT32:
    case STM_DTYPE_FLOAT32: return 4;
    case STM_DTYPE_INT64:
    case STM_DTYPE_UINT64:
    case STM_DTYPE_FLOAT64: return 8;
    }
    return 0;
}

const char *stm_dtype_name(stm_dtype dtype)
{
    static const char *const names[] = {"int8",   "uint8",  "int16",  "uint16",  "int32",
                                        "uint32", "int64",  "uint64", "float32", "float64"};
    if (dtype < STM_DTYPE_INT8 || dtype > STM_DTYPE_FLOAT64)
        return NULL;
    return names[dtype - 1];
}

static int is_float(stm_dtype d)
{
    return d == STM_DTYPE_FLOAT32 || d == STM_DTYPE_FLOAT64;
}

/* ---- the directory ---- */

#define DECL_FIXED 34 /* bytes of a declaration after its name's length and name */

/* A name's own rules: 1..255 bytes, no zero byte (its length is given). */
static int valid_name(const uint8_t *name, size_t length)
{
    return length >= 1 && length <= STM_ARRAY_MAX_NAME && !memchr(name, 0, length);
}

static int same_name(const stm__array_decl *decls, uint32_t count, const char *name,
                     stm_association assoc)
{
    uint32_t i;
    for (i = 0; i < count; i++)
        if (decls[i].association == assoc && strcmp(decls[i].name, name) == 0)
            return 1;
    return 0;
}

stm_status stm__arrays_parse_directory(const stm__mem *mem, const uint8_t *body, size_t size,
                                       uint32_t num_vertices, uint64_t num_cells,
                                       stm__array_decl **decls, uint32_t *count, char *detail)
{
    stm__cursor c;
    uint32_t n, i;
    stm__array_decl *d;
    *decls = NULL;
    *count = 0;
    c.p = body;
    c.left = size;
    c.bad = 0;
    n = stm__take_u32(&c);
    /* Every declaration takes at least 2 + 1 + DECL_FIXED bytes. */
    if (c.bad || n == 0 || n > STM_MAX_ARRAYS || n > c.left / (3 + DECL_FIXED))
        return stm__fail(detail, STM_ERROR_CORRUPT, "the array directory's count is invalid");
    d = (stm__array_decl *)stm__calloc_array(mem, n, sizeof(*d));
    if (!d)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array directory)");
    for (i = 0; i < n; i++) {
        const uint8_t *p = stm__take(&c, 2);
        size_t length = p ? stm__get_u16(p) : 0;
        const uint8_t *name = stm__take(&c, length);
        const uint8_t *f = stm__take(&c, DECL_FIXED);
        if (!f || !valid_name(name, length))
            break;
        memcpy(d[i].name, name, length);
        d[i].name[length] = 0;
        d[i].association = (stm_association)f[0];
        d[i].dtype = (stm_dtype)f[1];
        d[i].components = f[2];
        d[i].flags = f[3];
        d[i].max_error = stm__get_f64(f + 10);
        d[i].max_error_rel = stm__get_f64(f + 18);
        d[i].reference_range = stm__get_f64(f + 26);
        if (f[0] > STM_CELL_DATA || !stm_dtype_size(d[i].dtype) || f[2] < 1 ||
            f[2] > STM_ARRAY_MAX_COMPONENTS || (f[3] & ~STM_ARRAY_STATIC) ||
            stm__get_u16(f + 4) || stm__get_u32(f + 6) ||
            (d[i].association == STM_CELL_DATA && num_cells == 0) ||
            !(d[i].max_error >= 0 && d[i].max_error <= DBL_MAX) ||
            !(d[i].max_error_rel >= 0 && d[i].max_error_rel <= DBL_MAX) ||
            !(d[i].reference_range >= 0 && d[i].reference_range <= DBL_MAX) ||
            same_name(d, i, d[i].name, d[i].association))
            break;
        d[i].num_tuples = d[i].association == STM_POINT_DATA ? num_vertices : num_cells;
    }
    if (i < n || c.left != 0) {
        stm__free(mem, d);
        return i < n ? stm__fail(detail, STM_ERROR_CORRUPT,
                                 "the array directory's entry %u is invalid", i)
                     : stm__fail(detail, STM_ERROR_CORRUPT,
                                 "the array directory has bytes after its entries");
    }
    *decls = d;
    *count = n;
    return STM_OK;
}

stm_status stm__arrays_take_record(stm__cursor *c, stm__array_record *r, char *detail)
{
    r->array = stm__take_u32(c);
    r->missed = stm__take_u32(c);
    r->bound = stm__take_f64(c);
    r->max_error = stm__take_f64(c);
    r->sse = stm__take_f64(c);
    r->exact_values = stm__take_u64(c);
    r->block_size = stm__take_u64(c);
    r->block = c->bad || r->block_size > c->left ? NULL : stm__take(c, (size_t)r->block_size);
    if (!r->block || r->missed > 1 || !(r->bound >= 0 && r->bound <= DBL_MAX) ||
        !(r->max_error >= 0 && r->max_error <= DBL_MAX) || !(r->sse >= 0 && r->sse <= DBL_MAX))
        return stm__fail(detail, STM_ERROR_CORRUPT, "an array record is invalid");
    return STM_OK;
}

unsigned stm__arrays_format_minor(const stm__array_set *set)
{
    uint32_t i;
    for (i = 0; i < set->count; i++) {
        const stm__array_state *a = &set->arrays[i];
        if (a->decl.max_error > 0 || a->decl.max_error_rel > 0 || a->rms_error > 0 ||
            a->rms_error_rel > 0)
            return 8;
    }
    return 0;
}

int stm__arrays_any_varying(const stm__array_decl *decls, uint32_t count)
{
    uint32_t i;
    for (i = 0; i < count; i++)
        if (!(decls[i].flags & STM_ARRAY_STATIC))
            return 1;
    return 0;
}

void stm__array_stats_add(stm_array_stats *stats, double *sse, const stm__array_record *r,
                          uint64_t num_values)
{
    stats->bytes += STM__ARRAY_RECORD_SIZE + r->block_size;
    stats->num_values += num_values;
    if (r->bound > stats->bound)
        stats->bound = r->bound;
    if (r->max_error > stats->max_error)
        stats->max_error = r->max_error;
    stats->exact_values += r->exact_values;
    stats->missed |= r->missed;
    *sse += r->sse;
}

void stm__array_stats_finish(stm_array_stats *stats, double sse)
{
    stats->rms_error = stats->num_values ? sqrt(sse / (double)stats->num_values) : 0.0;
}

/* ---- the encoder's set ---- */

void stm__arrays_init(stm__array_set *set, const stm__mem *mem)
{
    memset(set, 0, sizeof(*set));
    set->mem = mem;
    stm__buf_init(&set->scratch, mem);
    stm__buf_init(&set->best, mem);
}

void stm__arrays_free(stm__array_set *set)
{
    uint32_t i;
    for (i = 0; i < set->count; i++)
        stm__free(set->mem, set->arrays[i].values);
    stm__free(set->mem, set->arrays);
    stm__buf_free(&set->scratch);
    stm__buf_free(&set->best);
    stm__array_mesh_free(set->mem, &set->mesh);
    memset(set, 0, sizeof(*set));
}

stm_status stm__arrays_use_graph(stm__array_set *set, const stm__graph *graph,
                                 const stm__cells *cells, char *detail)
{
    uint32_t i;
    for (i = 0; i < set->count; i++)
        if (set->arrays[i].decl.association == STM_POINT_DATA)
            break;
    if (i == set->count || graph->num_edges == 0 || set->mesh.n)
        return STM_OK;
    if (stm__array_mesh_build(set->mem, graph, cells, &set->mesh) != STM_OK)
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (mesh order)");
    return STM_OK;
}

stm_status stm__arrays_add(stm__array_set *set, const char *name, stm_association assoc,
                           stm_dtype dtype, uint32_t components, uint32_t flags,
                           uint64_t num_tuples, uint32_t *index, char *detail)
{
    size_t length;
    stm__array_state *a;
    uint32_t i;
    if (!name)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT, "the array name is NULL");
    length = strlen(name);
    if (length == 0 || length > STM_ARRAY_MAX_NAME)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "array name \"%.40s\": %zu bytes (1 to %d allowed)", name, length,
                         STM_ARRAY_MAX_NAME);
    if (assoc != STM_POINT_DATA && assoc != STM_CELL_DATA)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "array \"%s\": association %d is neither point nor cell data", name,
                         (int)assoc);
    if (!stm_dtype_size(dtype))
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT, "array \"%s\": unknown dtype %d",
                         name, (int)dtype);
    if (components < 1 || components > STM_ARRAY_MAX_COMPONENTS)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "array \"%s\": %u components (1 to %d allowed)", name, components,
                         STM_ARRAY_MAX_COMPONENTS);
    if (flags & ~STM_ARRAY_STATIC)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "array \"%s\": unknown flags 0x%x", name, flags);
    if (assoc == STM_CELL_DATA && num_tuples == 0)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "array \"%s\": cell data on a mesh without cells", name);
    for (i = 0; i < set->count; i++)
        if (set->arrays[i].decl.association == assoc &&
            strcmp(set->arrays[i].decl.name, name) == 0)
            return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                             "array \"%s\": a %s array of that name is declared already", name,
                             assoc == STM_POINT_DATA ? "point" : "cell");
    if (set->count == STM_MAX_ARRAYS)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "array \"%s\": a file holds at most %d arrays", name, STM_MAX_ARRAYS);
    if ((double)num_tuples * components * stm_dtype_size(dtype) > (double)SIZE_MAX / 4)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                         "array \"%s\": a frame of it does not fit in memory", name);
    if (set->count == set->capacity) {
        uint32_t cap = set->capacity ? 2 * set->capacity : 8;
        stm__array_state *grown =
            (stm__array_state *)stm__calloc_array(set->mem, cap, sizeof(*grown));
        if (!grown)
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (arrays)");
        if (set->count)
            memcpy(grown, set->arrays, set->count * sizeof(*grown));
        stm__free(set->mem, set->arrays);
        set->arrays = grown;
        set->capacity = cap;
    }
    a = &set->arrays[set->count];
    memset(a, 0, sizeof(*a));
    memcpy(a->decl.name, name, length + 1);
    a->decl.association = assoc;
    a->decl.dtype = dtype;
    a->decl.components = components;
    a->decl.flags = flags;
    a->decl.num_tuples = num_tuples;
    a->bound = -1;
    a->rms_target = -1;
    a->frame_bytes = num_tuples * components * stm_dtype_size(dtype);
    if (index)
        *index = set->count;
    set->count++;
    return STM_OK;
}

/* The checks of a bound or an RMS target: a float array, three finite figures not
 * negative.  NULL with *detail set otherwise. */
static stm__array_state *lossy_array(stm__array_set *set, uint32_t index, const char *what,
                                     double absolute, double relative, double reference_range,
                                     char *detail)
{
    stm__array_state *a;
    if (index >= set->count) {
        stm__fail(detail, STM_ERROR_INVALID_ARGUMENT, "array %u is not declared", index);
        return NULL;
    }
    a = &set->arrays[index];
    if (!is_float(a->decl.dtype)) {
        stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                  "array \"%s\" is %s: integer arrays are stored exactly, without %s",
                  a->decl.name, stm_dtype_name(a->decl.dtype), what);
        return NULL;
    }
    if (!(absolute >= 0 && absolute <= DBL_MAX) || !(relative >= 0 && relative <= DBL_MAX) ||
        !(reference_range >= 0 && reference_range <= DBL_MAX)) {
        stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                  "array \"%s\": %s and a range are finite and not negative", a->decl.name,
                  what);
        return NULL;
    }
    return a;
}

stm_status stm__arrays_set_bound(stm__array_set *set, uint32_t index, double max_error,
                                 double max_error_rel, double reference_range, char *detail)
{
    stm__array_state *a = lossy_array(set, index, "a bound", max_error, max_error_rel,
                                      reference_range, detail);
    if (!a)
        return STM_ERROR_INVALID_ARGUMENT;
    a->decl.max_error = max_error;
    a->decl.max_error_rel = max_error_rel;
    a->decl.reference_range = reference_range;
    return STM_OK;
}

stm_status stm__arrays_set_target_rms(stm__array_set *set, uint32_t index, double rms_error,
                                      double rms_error_rel, double reference_range,
                                      char *detail)
{
    stm__array_state *a = lossy_array(set, index, "an RMS target", rms_error, rms_error_rel,
                                      reference_range, detail);
    if (!a)
        return STM_ERROR_INVALID_ARGUMENT;
    a->rms_error = rms_error;
    a->rms_error_rel = rms_error_rel;
    a->rms_range = reference_range;
    return STM_OK;
}

/* Largest minus smallest finite value of a float array's first batch (0 if none). */
static double batch_range(const stm__array_decl *d, const void *values, size_t num_frames)
{
    size_t n = (size_t)(num_frames * d->num_tuples * d->components), k;
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (k = 0; k < n; k++) {
        double x = d->dtype == STM_DTYPE_FLOAT32 ? (double)((const float *)values)[k]
                                                : ((const double *)values)[k];
        if (isfinite(x)) {
            lo = x < lo ? x : lo;
            hi = x > hi ? x : hi;
        }
    }
    return hi > lo ? hi - lo : 0.0;
}

/* An absolute figure from a declared pair: `absolute` when not 0, else relative times
 * the declared range, or the first batch's (*range: computed once, -1 before). */
static double resolve(double absolute, double relative, double declared_range, double *range,
                      const stm__array_decl *d, const void *values, size_t num_frames)
{
    double r = declared_range, x;
    if (absolute > 0)
        return absolute;
    if (relative > 0 && r == 0) {
        if (*range < 0)
            *range = batch_range(d, values, num_frames);
        r = *range;
    }
    x = relative * r;
    return x <= DBL_MAX ? x : 0.0;
}

/* The absolute bound and RMS target of an array, from its first values (0: none). */
static void resolve_bound(stm__array_state *a, const void *values, size_t num_frames)
{
    const stm__array_decl *d = &a->decl;
    double range = -1;
    a->bound = resolve(d->max_error, d->max_error_rel, d->reference_range, &range, d, values,
                       num_frames);
    a->rms_target = 0;
    if (a->rms_error > 0 || a->rms_error_rel > 0) {
        a->rms_target = resolve(a->rms_error, a->rms_error_rel, a->rms_range, &range, d,
                                values, num_frames);
        /* RMS 0 (a target relative to the range of a first batch of one value): only
         * exact storage holds it. */
        if (a->rms_target == 0)
            a->bound = 0;
    }
}

stm_status stm__arrays_push(stm__array_set *set, uint32_t index, const void *values,
                            size_t num_frames, uint64_t positions_pushed, char *detail)
{
    stm__array_state *a;
    size_t bytes;
    if (index >= set->count)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT, "array %u is not declared", index);
    a = &set->arrays[index];
    if (a->decl.flags & STM_ARRAY_STATIC) {
        if (num_frames != 1)
            return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT,
                             "array \"%s\" is static: it is pushed once, with one frame, not %zu",
                             a->decl.name, num_frames);
        if (a->pushed || positions_pushed)
            return stm__fail(detail, STM_ERROR_BAD_STATE,
                             a->pushed ? "array \"%s\" is static and was pushed already"
                                       : "array \"%s\" is static: push it before the first "
                                         "frames",
                             a->decl.name);
    }
    if (num_frames == 0)
        return STM_OK;
    if (!values)
        return stm__fail(detail, STM_ERROR_INVALID_ARGUMENT, "array \"%s\": values is NULL",
                         a->decl.name);
    if (a->pushed < positions_pushed)
        return stm__fail(detail, STM_ERROR_BAD_STATE,
                         "array \"%s\": frames %llu.. were pushed without it (push an array's "
                         "frames before the positions of the same frames)",
                         a->decl.name, (unsigned long long)a->pushed);
    if (a->buffered + num_frames > a->capacity) {
        uint64_t cap = a->capacity ? 2 * a->capacity : 8;
        uint8_t *grown;
        while (cap < a->buffered + num_frames)
            cap *= 2;
        if ((double)cap * (double)a->frame_bytes > (double)SIZE_MAX / 2)
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                             "out of memory: %llu frames of array \"%s\"",
                             (unsigned long long)cap, a->decl.name);
        grown = (uint8_t *)stm__alloc(set->mem, (size_t)(cap * a->frame_bytes) + 1);
        if (!grown)
            return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                             "out of memory: %llu frames of array \"%s\"",
                             (unsigned long long)cap, a->decl.name);
        if (a->buffered)
            memcpy(grown, a->values, (size_t)(a->buffered * a->frame_bytes));
        stm__free(set->mem, a->values);
        a->values = grown;
        a->capacity = cap;
    }
    bytes = (size_t)(num_frames * a->frame_bytes);
    memcpy(a->values + (size_t)(a->buffered * a->frame_bytes), values, bytes);
    if (a->bound < 0)
        resolve_bound(a, values, num_frames);
    a->buffered += num_frames;
    a->pushed += num_frames;
    return STM_OK;
}

stm_status stm__arrays_check_frames(const stm__array_set *set, uint64_t first,
                                    size_t num_frames, char *detail)
{
    uint32_t i;
    for (i = 0; i < set->count; i++) {
        const stm__array_state *a = &set->arrays[i];
        if (a->decl.flags & STM_ARRAY_STATIC) {
            if (!a->pushed)
                return stm__fail(detail, STM_ERROR_BAD_STATE,
                                 "static array \"%s\" was not pushed: push it before the first "
                                 "frames",
                                 a->decl.name);
        } else if (a->pushed < first + num_frames) {
            return stm__fail(detail, STM_ERROR_BAD_STATE,
                             "array \"%s\" holds %llu frames: push its frames before the "
                             "positions of frames %llu to %llu",
                             a->decl.name, (unsigned long long)a->pushed,
                             (unsigned long long)first,
                             (unsigned long long)(first + num_frames - 1));
        }
    }
    return STM_OK;
}

double stm__arrays_frame_bytes(const stm__array_set *set)
{
    double bytes = 0;
    uint32_t i;
    for (i = 0; i < set->count; i++)
        if (!(set->arrays[i].decl.flags & STM_ARRAY_STATIC))
            bytes += (double)set->arrays[i].frame_bytes;
    return bytes;
}

stm_status stm__arrays_write_directory(const stm__array_set *set, stm__sink *sink,
                                       char *detail)
{
    stm__buf b;
    uint32_t i;
    stm_status st = STM_OK;
    const void *part;
    size_t size;
    stm__buf_init(&b, set->mem);
    if (!stm__buf_put_u32(&b, set->count))
        st = STM_ERROR_OUT_OF_MEMORY;
    for (i = 0; st == STM_OK && i < set->count; i++) {
        const stm__array_decl *d = &set->arrays[i].decl;
        uint8_t head[2], f[DECL_FIXED];
        size_t length = strlen(d->name);
        stm__put_u16(head, (uint16_t)length);
        memset(f, 0, sizeof(f));
        f[0] = (uint8_t)d->association;
        f[1] = (uint8_t)d->dtype;
        f[2] = (uint8_t)d->components;
        f[3] = (uint8_t)d->flags;
        stm__put_f64(f + 10, d->max_error);
        stm__put_f64(f + 18, d->max_error_rel);
        stm__put_f64(f + 26, d->reference_range);
        if (!stm__buf_append(&b, head, 2) || !stm__buf_append(&b, d->name, length) ||
            !stm__buf_append(&b, f, sizeof(f)))
            st = STM_ERROR_OUT_OF_MEMORY;
    }
    if (st != STM_OK) {
        stm__buf_free(&b);
        return stm__fail(detail, st, "out of memory (array directory)");
    }
    part = b.data;
    size = b.size;
    st = stm__write_chunk(sink, STM__TAG_ARRD, &part, &size, 1, detail);
    stm__buf_free(&b);
    return st;
}

/* Tries of an RMS search per block (code_block), the last one, unless an earlier try
 * met the target, with a bound of the target itself (every error within the bound,
 * so their RMS too). */
#define RMS_TRIES 4
/* A try whose RMS is below this fraction of the target is followed by a coarser one;
 * new bounds aim at RMS_AIM of it, and grow at most RMS_GROWTH times per try. */
#define RMS_LOOSEN 0.95
#define RMS_AIM 0.98
#define RMS_GROWTH 4.0

/* Searches the largest bound (at most the declared one, if any) whose block meets the
 * RMS target a->rms_target, leaving the block at `start` of set->scratch and its
 * figures in *fig; *bound is the bound it was coded with, *met 0 if no try met it.
 * A uniform grid of step s = 2 b leaves an RMS error of about s / sqrt(12) = b /
 * sqrt(3) where the values vary over many steps, less where they sit on the grid
 * (zeros): the first try takes b = sqrt(3) T, and each next one scales the bound by
 * the RMS missed or left over. */
static stm_status rms_search(stm__array_set *set, stm__array_state *a,
                             const stm__array_shape *shape, size_t start, double *bound,
                             stm__array_figures *fig, int *met, char *detail)
{
    const double target = a->rms_target, cap = a->bound > 0 ? a->bound : HUGE_VAL;
    const double n = (double)shape->num_frames * (double)shape->num_tuples * shape->components;
    double b = sqrt(3.0) * target, best = 0;
    stm__array_figures best_fig;
    int t, last_is_best = 0;
    stm_status st;
    memset(&best_fig, 0, sizeof(best_fig));
    if (b > cap)
        b = cap;
    for (t = 0; t < RMS_TRIES; t++) {
        double rms, next;
        set->scratch.size = start;
        st = stm__array_encode(set->mem, shape, a->values, b, &set->scratch, fig, detail);
        if (st != STM_OK)
            return st;
        rms = sqrt(fig->sse / n);
        last_is_best = 0;
        if (!fig->mismatch && rms <= target) {
            if (b > best) {
                best = b;
                best_fig = *fig;
                last_is_best = 1;
                set->best.size = 0;
                if (t + 1 < RMS_TRIES &&
                    !stm__buf_append(&set->best, set->scratch.data + start,
                                     set->scratch.size - start))
                    return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                                     "out of memory (array values)");
            }
            if (b >= cap || rms >= RMS_LOOSEN * target)
                break;
            next = rms > 0 ? b * RMS_AIM * target / rms : HUGE_VAL;
            if (next > RMS_GROWTH * b)
                next = RMS_GROWTH * b;
            if (next > cap)
                next = cap;
        } else {
            if (best > 0)
                break; /* a coarser try missed: the best one stands */
            next = rms > target ? b * RMS_AIM * target / rms : b / 2;
            /* No need to go below the target: with b = T every error is within T. */
            if (next < target || t + 2 == RMS_TRIES)
                next = target < b ? target : b / 2;
        }
        b = next;
    }
    if (best > 0) {
        *met = 1;
        *bound = best;
        *fig = best_fig;
        if (!last_is_best) {
            set->scratch.size = start;
            if (!stm__buf_append(&set->scratch, set->best.data, set->best.size))
                return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY,
                                 "out of memory (array values)");
        }
    } else {
        *met = 0; /* the last try's block and figures stay, recorded as missed */
        *bound = b;
    }
    return STM_OK;
}

/* Codes `num_frames` frames of array a into set->scratch as one record. */
static stm_status code_block(stm__array_set *set, uint32_t index, uint32_t num_frames,
                             char *detail)
{
    stm__array_state *a = &set->arrays[index];
    stm__array_shape shape;
    stm__array_figures fig;
    stm__array_record r;
    size_t at = set->scratch.size;
    uint8_t rec[STM__ARRAY_RECORD_SIZE];
    double bound = a->bound > 0 ? a->bound : 0.0;
    int met = 1;
    stm_status st;
    shape.dtype = a->decl.dtype;
    shape.components = a->decl.components;
    shape.num_tuples = a->decl.num_tuples;
    shape.num_frames = num_frames;
    shape.mesh = a->decl.association == STM_POINT_DATA && set->mesh.n ? &set->mesh : NULL;
    memset(rec, 0, sizeof(rec));
    if (!stm__buf_append(&set->scratch, rec, sizeof(rec)))
        return stm__fail(detail, STM_ERROR_OUT_OF_MEMORY, "out of memory (array values)");
    if (a->rms_target > 0)
        st = rms_search(set, a, &shape, at + STM__ARRAY_RECORD_SIZE, &bound, &fig, &met,
                        detail);
    else
        st = stm__array_encode(set->mem, &shape, a->values, bound, &set->scratch, &fig,
                               detail);
    if (st != STM_OK)
        return st;
    memset(&r, 0, sizeof(r));
    r.array = index;
    r.missed = fig.mismatch || !met ? 1u : 0u;
    r.bound = bound;
    r.max_error = fig.max_error;
    r.sse = fig.sse;
    r.exact_values = fig.exact_values;
    r.block_size = set->scratch.size - at - STM__ARRAY_RECORD_SIZE;
    stm__put_u32(set->scratch.data + at, r.array);
    stm__put_u32(set->scratch.data + at + 4, r.missed);
    stm__put_f64(set->scratch.data + at + 8, r.bound);
    stm__put_f64(set->scratch.data + at + 16, r.max_error);
    stm__put_f64(set->scratch.data + at + 24, r.sse);
    stm__put_u64(set->scratch.data + at + 32, r.exact_values);
    stm__put_u64(set->scratch.data + at + 40, r.block_size);
    stm__array_stats_add(&a->stats, &a->sse, &r,
                         (uint64_t)num_frames * a->decl.num_tuples * a->decl.components);
    return STM_OK;
}

stm_status stm__arrays_write_static(stm__array_set *set, stm__sink *sink, char *detail)
{
    uint32_t i;
    for (i = 0; i < set->count; i++) {
        stm__array_state *a = &set->arrays[i];
        uint8_t head[8];
        const void *parts[2];
        size_t sizes[2];
        stm_status st;
        if (!(a->decl.flags & STM_ARRAY_STATIC) || a->written)
            continue;
        set->scratch.size = 0;
        st = code_block(set, i, 1, detail);
        if (st != STM_OK)
            return st;
        stm__put_u32(head, i);
        stm__put_u32(head + 4, 0);
        parts[0] = head;
        sizes[0] = sizeof(head);
        parts[1] = set->scratch.data;
        sizes[1] = set->scratch.size;
        st = stm__write_chunk(sink, STM__TAG_ASTA, parts, sizes, 2, detail);
        if (st != STM_OK)
            return st;
        a->written = 1;
        stm__free(set->mem, a->values);
        a->values = NULL;
        a->buffered = a->capacity = 0;
    }
    return STM_OK;
}

stm_status stm__arrays_write_segment(stm__array_set *set, stm__sink *sink, uint32_t segment,
                                     uint32_t num_frames, char *detail)
{
    uint32_t i, varying = 0;
    uint8_t head[8];
    const void *parts[2];
    size_t sizes[2];
    stm_status st;
    set->scratch.size = 0;
    for (i = 0; i < set->count; i++) {
        stm__array_state *a = &set->arrays[i];
        if (a->decl.flags & STM_ARRAY_STATIC)
            continue;
        if (a->buffered < num_frames)
            return stm__fail(detail, STM_ERROR_NUMERIC,
                             "internal error: array \"%s\" holds %llu of a segment's %u frames",
                             a->decl.name, (unsigned long long)a->buffered, num_frames);
        st = code_block(set, i, num_frames, detail);
        if (st != STM_OK)
            return st;
        varying++;
    }
    if (!varying)
        return STM_OK;
    stm__put_u32(head, segment);
    stm__put_u32(head + 4, varying);
    parts[0] = head;
    sizes[0] = sizeof(head);
    parts[1] = set->scratch.data;
    sizes[1] = set->scratch.size;
    st = stm__write_chunk(sink, STM__TAG_AVAR, parts, sizes, 2, detail);
    if (st != STM_OK)
        return st;
    for (i = 0; i < set->count; i++) {
        stm__array_state *a = &set->arrays[i];
        if (a->decl.flags & STM_ARRAY_STATIC)
            continue;
        a->buffered -= num_frames;
        if (a->buffered)
            memmove(a->values, a->values + (size_t)(num_frames * a->frame_bytes),
                    (size_t)(a->buffered * a->frame_bytes));
    }
    return STM_OK;
}
